// The play page: draws the server's raw RGB frames onto the canvas, shows the status,
// and sends the key held now (the latest pressed wins) as one of the six actions.
"use strict";

const KEYS = {
  KeyW: "forward", ArrowUp: "forward", KeyS: "backward", ArrowDown: "backward",
  KeyA: "strafe_left", KeyD: "strafe_right",
  KeyQ: "look_left", ArrowLeft: "look_left", KeyE: "look_right", ArrowRight: "look_right",
};
const $ = (id) => document.getElementById(id);
const view = $("view");
const ctx = view.getContext("2d");
// What the end-to-end test reads.
const state = { hello: null, status: null, runningFps: 0, frames: 0, errors: [], episodes: [], sentActions: 0 };
window.playState = state;

let image = null;
let held = [];         // key codes in press order
let sent;              // the action last sent (undefined: none yet)
const ws = new WebSocket(`ws://${location.host}/ws`);
ws.binaryType = "arraybuffer";

function send(message) {
  if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(message));
}

function sendAction() {
  const action = held.length ? KEYS[held[held.length - 1]] : null;
  $("action").textContent = action ?? "–";
  if (action === sent) return;
  sent = action;
  state.sentActions += 1;
  send({ type: "action", action });
}

function drawFrame(buffer) {
  const { width, height } = state.hello;
  const rgb = new Uint8Array(buffer);
  if (rgb.length !== width * height * 3) {
    showError(`frame of ${rgb.length} bytes, expected ${width * height * 3}`);
    return;
  }
  const rgba = image.data;
  for (let i = 0, j = 0; i < rgb.length; i += 3, j += 4) {
    rgba[j] = rgb[i]; rgba[j + 1] = rgb[i + 1]; rgba[j + 2] = rgb[i + 2]; rgba[j + 3] = 255;
  }
  ctx.putImageData(image, 0, 0);
  state.frames += 1;
}

function clock(seconds) {
  const m = Math.floor(seconds / 60);
  const s = (seconds - 60 * m).toFixed(1).padStart(4, "0");
  return `${m}:${s}`;
}

function drawMap(canvas, label, mv) {
  const c = canvas.getContext("2d");
  c.fillStyle = "#222";
  c.fillRect(0, 0, canvas.width, canvas.height);
  const px = canvas.width / mv.size;
  if (mv.map.length === mv.size * mv.size) {
    for (let r = 0; r < mv.size; r++) {
      for (let k = 0; k < mv.size; k++) {
        const v = Math.max(0, Math.min(1, mv.map[r * mv.size + k]));
        const g = Math.round(215 - 170 * v); // floor light, wall dark
        c.fillStyle = `rgb(${g},${g},${g})`;
        c.fillRect(k * px, r * px, px, px);
      }
    }
  } else {
    c.fillStyle = "#888";
    c.fillText("no map head", 10, 20);
  }
  // The agent sits at the centre; its heading is drawn as an arrow (north up).
  const mid = canvas.width / 2;
  c.fillStyle = "#e53935";
  c.beginPath();
  c.arc(mid, mid, 4, 0, 2 * Math.PI);
  c.fill();
  if (mv.yaw_deg !== null) {
    const a = (mv.yaw_deg * Math.PI) / 180;
    c.strokeStyle = "#e53935";
    c.lineWidth = 3;
    c.beginPath();
    c.moveTo(mid, mid);
    c.lineTo(mid + 22 * Math.cos(a), mid - 22 * Math.sin(a));
    c.stroke();
  }
  const pos = mv.position ? `x ${mv.position[0].toFixed(0)} y ${mv.position[1].toFixed(0)}` : "no position head";
  const yaw = mv.yaw_deg !== null ? ` yaw ${mv.yaw_deg.toFixed(0)}°` : "";
  $(label).textContent = pos + yaw;
}

function showStatus(s) {
  state.status = s;
  if (s.mode !== "idle") state.runningFps = s.fps;
  $("mode").textContent = s.mode;
  $("time").textContent = clock(s.time_left_s);
  $("hud-time").textContent = clock(s.time_left_s);
  $("score").textContent = s.score.toFixed(0);
  $("hud-score").textContent = s.score.toFixed(0);
  $("level").textContent = s.level + 1;
  $("targets").textContent = s.targets_left;
  $("fps").textContent = s.fps.toFixed(1);
  $("banner").textContent = s.mode === "idle" ? "press Space (or Play) to start" : "";
  $("maps").style.display = s.truth ? "flex" : "none";
  if (s.truth) {
    drawMap($("map-true"), "pose-true", s.truth);
    drawMap($("map-pred"), "pose-pred", s.predicted);
  }
}

function showError(message) {
  state.errors.push(message);
  $("error").textContent = message;
  console.error(message);
}

ws.onmessage = (event) => {
  if (event.data instanceof ArrayBuffer) {
    if (state.hello) drawFrame(event.data);
    return;
  }
  const m = JSON.parse(event.data);
  switch (m.type) {
    case "hello":
      state.hello = m;
      view.width = m.width;
      view.height = m.height;
      image = ctx.createImageData(m.width, m.height);
      $("task").textContent = `${m.task}: ${m.targets} apples per level, ${m.episode_seconds} s`;
      $("watch").disabled = !m.watch;
      $("results").textContent = `Results go to ${m.results}.`;
      break;
    case "status":
      showStatus(m);
      break;
    case "episode":
      state.episodes.push(m);
      $("last").textContent = `Episode over: ${m.return} apples, ${m.levels} level(s)` +
        (m.recorded ? " — recorded." : " — NOT recorded.");
      break;
    case "error":
      showError(m.message);
      break;
  }
};
ws.onclose = () => { $("banner").textContent = "disconnected — reload the page"; };

document.addEventListener("keydown", (e) => {
  if (e.code in KEYS) {
    e.preventDefault();
    if (!e.repeat) {
      held = held.filter((k) => k !== e.code);
      held.push(e.code);
    }
    sendAction();
  } else if (e.code === "Space" || e.code === "Enter") {
    e.preventDefault();
    send({ type: "start" });
    $("error").textContent = "";
  } else if (e.code === "Escape") {
    send({ type: "stop" });
  }
});
document.addEventListener("keyup", (e) => {
  if (e.code in KEYS) {
    held = held.filter((k) => k !== e.code);
    sendAction();
  }
});
window.addEventListener("blur", () => { held = []; sendAction(); });
$("start").onclick = (e) => { e.target.blur(); send({ type: "start" }); };
$("watch").onclick = (e) => { e.target.blur(); send({ type: "watch" }); };
$("stop").onclick = (e) => { e.target.blur(); send({ type: "stop" }); };
