// End-to-end test of the play page in headless Debian chromium, driven by playwright-core
// (no downloaded browser). Run by crates/impala-lm/tests/cli_play.rs against a running
// `impala-lm play`:
//   node play.test.mjs play URL SCREENSHOT.png
//     loads the page, presses keys, checks that the view changes and that the timer and
//     score update, waits for the episode to end and be recorded, checks that a malformed
//     message gets an error reply;
//   node play.test.mjs watch URL SCREENSHOT.png   (server started with --checkpoint)
//     clicks Watch and checks that the agent plays with true and predicted maps shown.
// Each prints one JSON line with what it saw.
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const CHROMIUM = "/usr/bin/chromium";
const [mode, url, screenshot] = process.argv.slice(2);
if (!["play", "watch"].includes(mode) || !url || !screenshot) {
  console.error("usage: node play.test.mjs play|watch URL SCREENSHOT.png");
  process.exit(2);
}
if (!existsSync(CHROMIUM)) {
  console.error(`${CHROMIUM} is missing: run tools/setup.sh (it installs Debian's chromium)`);
  process.exit(2);
}
let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch (err) {
  console.error(`playwright-core is not installed (${err.message}): run tools/setup.sh (npm ci in crates/play/browser-test)`);
  process.exit(2);
}

function check(ok, what) {
  if (!ok) throw new Error(`check failed: ${what}`);
}

const profile = mkdtempSync(join(tmpdir(), "play-chromium-"));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: CHROMIUM,
  headless: true,
  viewport: { width: 1200, height: 800 },
  args: [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
  ],
});
try {
  const page = context.pages()[0] ?? (await context.newPage());
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.playState?.hello && window.playState.frames >= 1 && window.playState.status);
  if (mode === "watch") {
    console.log(JSON.stringify(await watch(page)));
    check(pageErrors.length === 0, `no page errors: ${pageErrors}`);
  } else {
    console.log(JSON.stringify(await play(page, pageErrors)));
  }
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}

async function pixels(page) {
  return page.evaluate(() => {
    const c = document.getElementById("view");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let h = 0;
    for (let i = 0; i < d.length; i += 7) h = (h * 31 + d[i]) >>> 0;
    return h;
  });
}

/** Frames the page drew per second over ~1 s of page time, and the server's own meter. */
function framesPerSecond(page) {
  return page.evaluate(() => new Promise((resolve) => {
    const f0 = window.playState.frames, t0 = performance.now();
    setTimeout(() => {
      const seconds = (performance.now() - t0) / 1000;
      resolve({ page_fps: (window.playState.frames - f0) / seconds, server_fps: window.playState.runningFps });
    }, 1000);
  }));
}

async function watch(page) {
  check(await page.isEnabled("#watch"), "the Watch button is enabled with --checkpoint");
  const before = await pixels(page);
  await page.click("#watch");
  await page.waitForFunction(() => window.playState.status.mode === "watching" && window.playState.status.predicted);
  const rate = await framesPerSecond(page);
  const s = await page.evaluate(() => ({
    ...window.playState.status,
    maps: getComputedStyle(document.getElementById("maps")).display,
    poseTrue: document.getElementById("pose-true").textContent,
    posePred: document.getElementById("pose-pred").textContent,
  }));
  // Streaming, not speed: the rate depends on the machine and its load (8.5/s was seen under a
  // busy CI); the play server's speed is measured in docs/PERFORMANCE.md, not in tests.
  check(rate.page_fps > 1, `frames stream while watching (${rate.page_fps}/s)`);
  check((await pixels(page)) !== before, "the agent moves the view");
  check(s.maps === "flex", "the maps are shown");
  check(s.truth.map.length === s.truth.size ** 2 && s.predicted.map.length === s.truth.size ** 2, "both maps");
  check(s.poseTrue.startsWith("x ") && s.posePred.startsWith("x ") && s.posePred.includes("yaw"), `poses: ${s.poseTrue} | ${s.posePred}`);
  await page.screenshot({ path: screenshot });
  await page.click("#stop");
  await page.waitForFunction(() => window.playState.status.mode === "idle");
  check((await page.evaluate(() => window.playState.errors)).length === 0, "no errors shown");
  return { ok: true, page_fps: rate.page_fps, server_fps: rate.server_fps, pose_true: s.poseTrue, pose_pred: s.posePred };
}

async function play(page, pageErrors) {
  const hello = await page.evaluate(() => window.playState.hello);
  const idle = await page.evaluate(() => ({ ...window.playState.status, time: document.getElementById("time").textContent }));
  check(idle.mode === "idle", `idle before Space, got ${idle.mode}`);
  const idlePixels = await pixels(page);

  // Space starts; W (held) walks forward: the view changes, the timer runs, apples are found.
  await page.keyboard.press("Space");
  await page.keyboard.down("KeyW");
  await page.waitForFunction(() => window.playState.status.mode === "playing");
  await page.waitForFunction(() => window.playState.status.score >= 1, null, { timeout: 8000 });
  const walking = await page.evaluate(() => ({
    ...window.playState.status,
    time: document.getElementById("time").textContent,
    score: document.getElementById("score").textContent,
    frames: window.playState.frames,
  }));
  check(walking.frame > 0 && walking.time_left_s < idle.time_left_s, "the timer runs");
  check(walking.time !== idle.time, `the timer on the page updates (${idle.time} → ${walking.time})`);
  check(Number(walking.score) >= 1, `the score on the page updates (${walking.score})`);
  check((await pixels(page)) !== idlePixels, "the view changed");
  await page.screenshot({ path: screenshot });

  // Latest key wins: hold W, press ← too, the page sends look_left; release ←, back to forward.
  await page.keyboard.down("ArrowLeft");
  check((await page.evaluate(() => document.getElementById("action").textContent)) === "look_left", "← wins over W");
  await page.keyboard.up("ArrowLeft");
  check((await page.evaluate(() => document.getElementById("action").textContent)) === "forward", "W again after ←");

  // Measure the frame rate the page receives over one second of its own clock.
  const rate = await framesPerSecond(page);
  await page.keyboard.up("KeyW");

  // The episode ends by itself and is recorded.
  await page.waitForFunction(() => window.playState.episodes.length >= 1, null, { timeout: 30000 });
  const episode = await page.evaluate(() => window.playState.episodes[0]);
  check(episode.recorded === true, "the episode was recorded");
  await page.waitForFunction(() => window.playState.status.mode === "idle");
  const after = await page.evaluate(() => document.getElementById("last").textContent);
  check(after.includes("recorded"), `the page says it was recorded: ${after}`);

  // A malformed message gets an error reply and the server goes on.
  const replies = await page.evaluate(() => new Promise((resolve) => {
    const ws = new WebSocket(`ws://${location.host}/ws`);
    const errors = [];
    ws.onmessage = (e) => {
      if (typeof e.data !== "string") return;
      const m = JSON.parse(e.data);
      if (m.type === "hello") {
        ws.send("{not json");
        ws.send(JSON.stringify({ type: "load", path: "/etc/passwd" }));
        ws.send(JSON.stringify({ type: "watch" }));
        ws.send(JSON.stringify({ type: "start" }));
      }
      if (m.type === "error") errors.push(m.message);
      if (m.type === "status" && m.mode === "playing") { ws.close(); resolve(errors); }
    };
    setTimeout(() => resolve(errors), 5000);
  }));
  check(replies.length === 3, `three error replies, got ${JSON.stringify(replies)}`);
  check(replies[0].startsWith("malformed message from the page"), replies[0]);
  check(replies[2].includes("--checkpoint"), replies[2]);
  check(pageErrors.length === 0, `no page errors: ${pageErrors}`);
  const errors = await page.evaluate(() => window.playState.errors);
  check(errors.length === 0, `no errors shown on the page: ${errors}`);

  return {
    ok: true,
    view: [hello.width, hello.height],
    page_fps: rate.page_fps,
    server_fps: rate.server_fps,
    walking_score: Number(walking.score),
    episode,
  };
}
