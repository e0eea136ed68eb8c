// The coconut dance's page: it sends the keys held and draws the frames the server sends.
// The server plays the game (60 ticks a second); nothing here decides an outcome.
"use strict";

const KEYS = { ArrowLeft: "left", a: "left", A: "left", ArrowRight: "right", d: "right",
  D: "right", ArrowUp: "up", w: "up", W: "up", ArrowDown: "down", s: "down", S: "down" };
const canvas = document.getElementById("world");
const ctx = canvas.getContext("2d");
const statusBox = document.getElementById("status");
const overlay = document.getElementById("overlay");
const overlayText = document.getElementById("overlay-text");
const partnerSelect = document.getElementById("partner");
const startButton = document.getElementById("start");
const after = document.getElementById("after");
const timeline = document.getElementById("timeline");

const held = new Set();
let socket = null;
let world = null;        // the game's fixed parts (box, sizes, exit height)
let frames = [];         // every frame of the last game, for its replay
let playing = false;
let replayTimer = null;

function connect() {
  const token = new URLSearchParams(location.search).get("token");
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  socket = new WebSocket(`${scheme}://${location.host}/ws${query}`);
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => setState("disconnected", "The server closed the connection: reload the page.");
}

function send(message) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
}

function setState(state, text) {
  statusBox.dataset.state = state;
  if (text !== undefined) statusBox.textContent = text;
}

function receive(message) {
  switch (message.type) {
    case "hello": return hello(message);
    case "world": world = message; frames = []; return;
    case "countdown": return countdown(message.seconds);
    case "frame": frames.push(message); return showFrame(message, true);
    case "ping": return send({ type: "pong", id: message.id });
    case "over": return over(message);
    case "error": return setState(statusBox.dataset.state, message.message);
  }
}

function hello(message) {
  document.getElementById("player").textContent = message.player;
  partnerSelect.innerHTML = "";
  for (const partner of message.partners) {
    const option = document.createElement("option");
    option.value = partner.id;
    option.textContent = partner.name;
    partnerSelect.appendChild(option);
  }
  document.getElementById("partner-label").classList.toggle("hidden", message.fixed);
  const instruction = document.getElementById("instruction");
  instruction.textContent = message.instruction;
  instruction.classList.toggle("hidden", !message.instruction);
  startButton.disabled = false;
  setState("idle", `Press “Start a game”: ${message.seconds} s beside the robot.`);
}

function countdown(seconds) {
  playing = false;
  stopReplay();
  after.classList.add("hidden");
  startButton.disabled = true;
  overlayText.textContent = seconds;
  overlay.classList.remove("hidden");
  setState("countdown", `Get ready: the game starts in ${seconds} s. Squeeze the ball, then release it (space).`);
}

function over(message) {
  playing = false;
  clearHeld();
  startButton.disabled = false;
  statusBox.dataset.outcome = message.outcome || "undecided";
  statusBox.dataset.saved = message.saved || "";
  const words = message.outcome === "won" ? "You won together: the ball is out."
    : message.outcome === "lost" ? "Lost: the ball fell." : "Time is up: the ball is still in play.";
  overlayText.textContent = message.outcome ? message.outcome.toUpperCase() : "TIME";
  overlay.classList.remove("hidden");
  document.getElementById("result").textContent = `${words} Saved as ${message.saved}.`;
  after.classList.remove("hidden");
  timeline.max = Math.max(0, frames.length - 1);
  timeline.value = timeline.max;
  setState("over");
}

// ------------------------------------------------------------------------------ keys
function sendHeld() { send({ type: "keys", held: [...held] }); }

function press(key) {
  if (!playing || held.has(key)) return;
  held.add(key);
  sendHeld();
}

function lift(key) {
  if (!held.delete(key)) return;
  sendHeld();
}

function clearHeld() {
  if (held.size) { held.clear(); sendHeld(); }
}

window.addEventListener("keydown", (event) => {
  if (event.key === " " || KEYS[event.key]) event.preventDefault();
  if (event.repeat) return;
  if (event.key === " ") { if (playing) send({ type: "release" }); return; }
  if (KEYS[event.key]) press(KEYS[event.key]);
});
window.addEventListener("keyup", (event) => { if (KEYS[event.key]) lift(KEYS[event.key]); });
window.addEventListener("blur", clearHeld);

for (const button of document.querySelectorAll("#touch button[data-key]")) {
  const key = button.dataset.key;
  button.addEventListener("pointerdown", (event) => { event.preventDefault(); press(key); });
  for (const end of ["pointerup", "pointerleave", "pointercancel"]) {
    button.addEventListener(end, () => lift(key));
  }
}
document.getElementById("release-button").addEventListener("click", () => {
  if (playing) send({ type: "release" });
});
startButton.addEventListener("click", () => {
  startButton.blur();
  send({ type: "start", partner: partnerSelect.value || null });
});

// ------------------------------------------------------------------------------ drawing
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
  const [, floorY] = toCanvas(x0, 0);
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

function statusLine(frame) {
  const [low, high] = world.squeeze_range_cm;
  const word = frame.squeeze;
  const state = frame.outcome ? `${frame.outcome.toUpperCase()} at ${frame.decided_t} s`
    : frame.released ? "ball released" : "ball held: squeeze it, then press space";
  const keys = [...held].join(" ") || "-";
  return `t ${frame.t.toFixed(1)} / ${world.seconds.toFixed(0)} s · ball ${frame.ball[1].toFixed(2)} m · ${state}<br>` +
    `squeeze ${frame.squeeze_cm.toFixed(1)} cm <span class="${word.replace(" ", "-")}">${word}</span> ` +
    `(${low.toFixed(1)}–${high.toFixed(0)} cm) · bulge ${Math.round(100 * frame.bulge)} % · keys ${keys}`;
}

function showFrame(frame, live) {
  if (!world) return;
  if (live && !playing) { playing = true; overlay.classList.add("hidden"); setState("playing"); }
  draw(frame);
  statusBox.innerHTML = statusLine(frame);
  statusBox.dataset.squeezeCm = frame.squeeze_cm;
  statusBox.dataset.squeeze = frame.squeeze;
  statusBox.dataset.released = frame.released;
  statusBox.dataset.t = frame.t;
  if (frame.outcome) statusBox.dataset.outcome = frame.outcome;
}

// ------------------------------------------------------------------------------ replay
function stopReplay() { if (replayTimer) { clearInterval(replayTimer); replayTimer = null; } }

document.getElementById("replay").addEventListener("click", () => {
  stopReplay();
  overlay.classList.add("hidden");
  let at = 0;
  const speed = Number(document.getElementById("speed").value);
  replayTimer = setInterval(() => {
    if (at >= frames.length) { stopReplay(); return; }
    timeline.value = at;
    showFrame(frames[at], false);
    at += 1;
  }, 1000 * world.dt / speed);
});
timeline.addEventListener("input", () => {
  stopReplay();
  overlay.classList.add("hidden");
  const frame = frames[Number(timeline.value)];
  if (frame) showFrame(frame, false);
});

connect();
