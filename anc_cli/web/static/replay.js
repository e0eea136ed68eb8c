// The replay page: a recording's frames on the canvas, with a timeline, a speed and the
// controller's series beside it. Everything comes from the server's own listing.
"use strict";

const canvas = document.getElementById("world");
const ctx = canvas.getContext("2d");
const seriesCanvas = document.getElementById("series");
const sctx = seriesCanvas.getContext("2d");
const timeline = document.getElementById("timeline");
const statusBox = document.getElementById("status");
const choice = document.getElementById("recording");
const playButton = document.getElementById("play");
let world = null;
let data = null;
let timer = null;

async function list() {
  const response = await fetch("/api/recordings" + location.search);
  const { recordings } = await response.json();
  for (const item of recordings) {
    const option = document.createElement("option");
    option.value = item.id;
    const outcome = item.kind === "trace" ? ` · ${item.outcome || "undecided"}` : "";
    option.textContent = `${item.name} (${item.kind}${outcome})`;
    choice.appendChild(option);
  }
  if (recordings.length) load(recordings[0].id);
  else statusBox.textContent = "Nothing to replay yet: play a game first.";
}

async function load(key) {
  stop();
  statusBox.textContent = "loading…";
  const response = await fetch(`/api/recordings/${encodeURIComponent(key)}` + location.search);
  if (!response.ok) { statusBox.textContent = await response.text(); return; }
  data = await response.json();
  world = data.world;
  timeline.max = data.t.length - 1;
  timeline.value = 0;
  show(0);
}

function frameAt(k) {
  return { robot: data.robot[k], wall: data.wall[k], ball: data.ball[k], u: data.u[k] };
}

function show(k) {
  draw(frameAt(k));
  drawSeries(k);
  const s = data.series;
  const state = s.flop5_state ? ` · 5-flop state ${s.flop5_state[k]}` : "";
  const command = s.flop3_command ? ` · 3-flop command ${s.flop3_command[k]}` : "";
  statusBox.textContent = `t ${data.t[k].toFixed(2)} / ${world.seconds.toFixed(1)} s · ball ${s.ball_height[k].toFixed(2)} m${state}${command}`;
  statusBox.dataset.tick = k;
}

function strip(values, top, height, low, high, colour, steps) {
  if (!values) {
    sctx.fillStyle = "#8c8577"; sctx.font = "12px system-ui";
    sctx.fillText("(no controller state: a baseline)", 8, top + height / 2);
    return;
  }
  const n = values.length, w = seriesCanvas.width;
  sctx.strokeStyle = colour; sctx.lineWidth = 1.5; sctx.beginPath();
  values.forEach((v, i) => {
    const x = (i / Math.max(1, n - 1)) * w;
    const y = top + height - ((v - low) / (high - low)) * height;
    if (i === 0) sctx.moveTo(x, y);
    else if (steps) { sctx.lineTo(x, sctx.lastY ?? y); sctx.lineTo(x, y); }
    else sctx.lineTo(x, y);
    sctx.lastY = y;
  });
  sctx.stroke();
}

function drawSeries(k) {
  const s = data.series, h = seriesCanvas.height, w = seriesCanvas.width;
  sctx.clearRect(0, 0, w, h);
  const band = h / 3;
  [0, 1, 2].forEach((b) => { sctx.strokeStyle = "#e1ddd4"; sctx.strokeRect(0.5, b * band + 0.5, w - 1, band - 6); });
  const top = Math.max(world.exit_height + 0.2, ...s.ball_height);
  strip(s.ball_height, 4, band - 14, 0, top, "#7a4a21", false);
  const exitY = 4 + (band - 14) * (1 - world.exit_height / top);
  sctx.setLineDash([4, 4]); sctx.strokeStyle = "#1a7f37"; sctx.beginPath();
  sctx.moveTo(0, exitY); sctx.lineTo(w, exitY); sctx.stroke(); sctx.setLineDash([]);
  strip(s.flop5_state, band + 4, band - 14, -0.5, 4.5, "#3a5fcd", true);
  strip(s.flop3_command, 2 * band + 4, band - 14, -1.5, 2.5, "#b4432c", true);
  const x = (k / Math.max(1, data.t.length - 1)) * w;
  sctx.strokeStyle = "#1f2328"; sctx.lineWidth = 1; sctx.beginPath();
  sctx.moveTo(x, 0); sctx.lineTo(x, h); sctx.stroke();
}

function stop() { if (timer) { clearInterval(timer); timer = null; playButton.textContent = "▶ play"; } }

playButton.addEventListener("click", () => {
  if (!data) return;
  if (timer) { stop(); return; }
  playButton.textContent = "❚❚ pause";
  const speed = Number(document.getElementById("speed").value);
  timer = setInterval(() => {
    let k = Number(timeline.value) + 1;
    if (k >= data.t.length) { stop(); return; }
    timeline.value = k;
    show(k);
  }, 1000 * world.dt / speed);
});
timeline.addEventListener("input", () => { stop(); show(Number(timeline.value)); });
choice.addEventListener("change", () => load(choice.value));
list();
