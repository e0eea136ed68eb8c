// Drawing one frame of the world on the page's canvas (the globals canvas, ctx and world of
// the page's own script): the floor, the exit line, the wall, the robot coloured by its muscle
// commands, the ball. Shared by the game's page (play.js) and the replay's (replay.js).
"use strict";

const FLOOR_PX = 26;  // room under the floor for the labels

function toCanvas(x, y) {
  const [x0, x1, y0, y1] = world.box;
  const scale = Math.min(canvas.width / (x1 - x0), (canvas.height - FLOOR_PX) / (y1 - y0));
  const left = (canvas.width - (x1 - x0) * scale) / 2;
  return [left + (x - x0) * scale, canvas.height - FLOOR_PX - (y - y0) * scale, scale];
}

const STRAIGHT = [110, 125, 112];  // u = 0.5, a joint held straight (grey-green)
const BENDS = { left: [35, 90, 220], right: [215, 45, 35] };  // u -> 0 and u -> 1

function muscleColour(u) {
  // the bend's direction by hue, its size by how far from grey-green: the muscle command
  const bend = Math.max(-1, Math.min(1, (u - 0.5) * 2));
  const toward = bend < 0 ? BENDS.left : BENDS.right;
  const mix = STRAIGHT.map((c, i) => Math.round(c + (toward[i] - c) * Math.abs(bend)));
  return `rgb(${mix.join(",")})`;
}

function ends(poses, k) {
  // segment k's axis ends from its pose (x, y, angle): vertical at angle 0
  const [x, y, angle] = [poses[3 * k], poses[3 * k + 1], poses[3 * k + 2]];
  const hx = -0.5 * world.segment_length * Math.sin(angle);
  const hy = 0.5 * world.segment_length * Math.cos(angle);
  return [[x - hx, y - hy], [x + hx, y + hy]];
}

function segments(poses) {
  return Array.from({ length: poses.length / 3 }, (_, k) => ends(poses, k));
}

function segment(ends, width, colour) {
  const [a, b] = ends;
  const [ax, ay, scale] = toCanvas(a[0], a[1]);
  const [bx, by] = toCanvas(b[0], b[1]);
  ctx.strokeStyle = colour;
  ctx.lineWidth = Math.max(2, width * scale);
  ctx.lineCap = "round";
  ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
}

function draw(frame) {
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const [x0] = world.box;
  const [, floorY] = toCanvas(x0, world.floor);
  ctx.fillStyle = "#e9e4da"; ctx.fillRect(0, floorY, canvas.width, canvas.height - floorY);
  ctx.strokeStyle = "#8c8577"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(0, floorY); ctx.lineTo(canvas.width, floorY); ctx.stroke();
  const [, exitY] = toCanvas(x0, world.exit_height);
  ctx.setLineDash([6, 6]); ctx.strokeStyle = "#1a7f37"; ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.moveTo(0, exitY); ctx.lineTo(canvas.width, exitY); ctx.stroke();
  ctx.setLineDash([]); ctx.fillStyle = "#1a7f37"; ctx.font = "13px system-ui";
  ctx.textAlign = "right";
  ctx.fillText("exit: the ball out above this line", canvas.width - 8, exitY - 6);
  const wall = segments(frame.wall), robot = segments(frame.robot);
  wall.forEach((axis) => segment(axis, world.segment_width, "#a39b8b"));
  robot.forEach((axis, k) => segment(axis, world.segment_width, muscleColour(frame.u[k] ?? 0.5)));
  ctx.fillStyle = "#59636e"; ctx.textAlign = "center"; ctx.font = "13px system-ui";
  const [rx] = toCanvas(frame.robot[0], 0);
  const [wx] = toCanvas(frame.wall[0], 0);
  ctx.fillText("robot", rx, floorY + 16);
  ctx.fillText("your wall", wx, floorY + 16);
  ctx.textAlign = "left";
  const [bx, by, scale] = toCanvas(frame.ball[0], frame.ball[1]);
  ctx.fillStyle = "#7a4a21"; ctx.strokeStyle = "#3f2510"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.arc(bx, by, world.ball_radius * scale, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
}

