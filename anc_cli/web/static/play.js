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
let inStudy = false;     // a study's page: the server says when the next game may start
let refused = false;     // the server said why it closes (full, another tab): keep its words

function connect() {
  const token = new URLSearchParams(location.search).get("token");
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  socket = new WebSocket(`${scheme}://${location.host}/ws${query}`);
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    if (!refused) setState("disconnected", "The server closed the connection: reload the page.");
  };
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
    case "world": world = message; frames = []; return robotLabel(message.robot);
    case "countdown": return countdown(message.seconds);
    case "frame": frames.push(message); return showFrame(message, true);
    case "ping": return send({ type: "pong", id: message.id });
    case "over": return over(message);
    case "next": return next(message);
    case "learning": return learning(message);
    case "questions": return questions(message);
    case "done": return done(message);
    case "error": return setState(statusBox.dataset.state, message.message);
    case "full":
    case "refused":
      refused = true; startButton.disabled = true;
      return setState(message.type, message.message);
  }
}

function hello(message) {
  document.getElementById("player").textContent = message.player;
  inStudy = Boolean(message.study);
  partnerSelect.innerHTML = "";
  for (const partner of message.partners) {
    const option = document.createElement("option");
    option.value = partner.id;
    option.textContent = partner.name;
    partnerSelect.appendChild(option);
  }
  document.getElementById("partner-label").classList.toggle("hidden", message.fixed);
  const instruction = document.getElementById("instruction");
  instruction.textContent = message.study ? message.study.intro : message.instruction;
  instruction.classList.toggle("hidden", !instruction.textContent);
  startButton.disabled = false;
  if (message.study) {
    startButton.textContent = "I agree: begin";
    setState("idle", `A study of ${message.study.conditions} parts, ${message.study.games_per_condition} games each, ${message.seconds} s a game.`);
  } else {
    setState("idle", `Press “Start a game”: ${message.seconds} s beside the robot.`);
  }
}

function next(message) {
  const instruction = document.getElementById("instruction");
  instruction.textContent = `Next (game ${message.played + 1} of ${message.total}): ${message.instruction}`;
  instruction.classList.remove("hidden");
  startButton.textContent = "Start the next game";
  startButton.disabled = false;
}

function done(message) {
  startButton.disabled = true;
  const instruction = document.getElementById("instruction");
  instruction.textContent = `Thank you: the study is complete (${message.games} games).`;
  instruction.classList.remove("hidden");
  setState("done");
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
  startButton.disabled = inStudy;  // (a study's next game: once the server has said which)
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
// (draw.js draws a frame: the page's canvas, ctx and world)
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

// ---------------------------------------------------------------- learning (anc serve --learn)
const learningBox = document.getElementById("learning");
const curve = document.getElementById("curve");

function robotLabel(label) {
  if (!label) return;
  learningBox.classList.remove("hidden");
  document.getElementById("robot-label").textContent = `You play beside ${label}.`;
}

function learning(message) {
  learningBox.classList.remove("hidden");
  document.getElementById("learning-state").textContent = message.learning
    ? "The robot is learning from your games now; your next game is beside the best it has found."
    : "";
  drawCurve(message.games);
}

function drawCurve(games) {
  // one point a game: x its number, y the ball's top height (m); filled when won; a step
  // line underneath for the robot version it was played beside
  const c = curve.getContext("2d");
  const w = curve.width, h = curve.height, left = 34, bottom = 24, top = 8;
  c.clearRect(0, 0, w, h);
  c.font = "11px system-ui, sans-serif";
  c.fillStyle = "#59636e";
  c.fillText("top height", 2, top + 4);
  c.fillText("game", w - 30, h - 4);
  if (!games.length) return;
  const most = Math.max(0.5, ...games.map((g) => g.top_height_m));
  const n = Math.max(games.length, 5);
  const x = (k) => left + (k - 0.5) * (w - left - 8) / n;
  const y = (v) => top + (1 - v / most) * (h - top - bottom);
  c.strokeStyle = "#d8d4cc";
  c.beginPath(); c.moveTo(left, y(0)); c.lineTo(w - 8, y(0)); c.stroke();
  c.fillStyle = "#59636e";
  c.fillText("0", left - 12, y(0) + 4);
  c.fillText(most.toFixed(2), 2, y(most) + 10);
  games.forEach((g) => {
    c.fillText(String(g.game), x(g.game) - 3, h - 10);
    c.fillStyle = "#8a5a2b";
    c.fillText(`r${g.robot}`, x(g.game) - 6, y(g.top_height_m) - 7);
    c.fillStyle = "#59636e";
  });
  c.strokeStyle = "#8a5a2b";
  c.beginPath();
  games.forEach((g, k) => (k ? c.lineTo : c.moveTo).call(c, x(g.game), y(g.top_height_m)));
  c.stroke();
  games.forEach((g) => {
    c.beginPath();
    c.arc(x(g.game), y(g.top_height_m), 4.5, 0, 2 * Math.PI);
    c.fillStyle = g.outcome === "won" ? "#1a7f37" : "#fff";
    c.fill();
    c.strokeStyle = g.outcome === "won" ? "#1a7f37" : "#cf222e";
    c.stroke();
  });
}

// ---------------------------------------------------------------- a study's questions
const questionForm = document.getElementById("questions");
const questionItems = document.getElementById("question-items");

function questions(message) {
  // each item rated on the scale (1-7); the next game waits for the answers
  startButton.disabled = true;
  questionItems.innerHTML = "";
  const [low, high] = message.scale;
  message.items.forEach((text, k) => {
    const set = document.createElement("fieldset");
    const legend = document.createElement("legend");
    legend.textContent = text;
    set.appendChild(legend);
    for (let r = low; r <= high; r += 1) {
      const label = document.createElement("label");
      const input = document.createElement("input");
      input.type = "radio"; input.name = `q${k}`; input.value = String(r); input.required = true;
      label.appendChild(input);
      label.appendChild(document.createTextNode(` ${r}`));
      set.appendChild(label);
    }
    questionItems.appendChild(set);
  });
  questionForm.classList.remove("hidden");
  setState("questions", "A few questions before you go on.");
}

questionForm.addEventListener("submit", (event) => {
  event.preventDefault();
  const sets = questionItems.querySelectorAll("fieldset");
  const ratings = Array.from(sets, (set, k) => {
    const chosen = set.querySelector(`input[name="q${k}"]:checked`);
    return chosen ? Number(chosen.value) : null;
  });
  if (ratings.includes(null)) return;
  questionForm.classList.add("hidden");
  send({ type: "answers", ratings });
});
