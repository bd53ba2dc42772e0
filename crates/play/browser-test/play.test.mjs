// End-to-end test of the play page in headless Debian chromium, driven by playwright-core
// (no downloaded browser). Run by crates/impala-lm/tests/cli_play.rs against a running
// `impala-lm play`:
//   node play.test.mjs URL SCREENSHOT.png
// It loads the page, presses keys, checks that the view changes and that the timer and
// score update, waits for the episode to end and be recorded, checks that a malformed
// message gets an error reply, and prints one JSON line with what it saw.
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const CHROMIUM = "/usr/bin/chromium";
const [url, screenshot] = process.argv.slice(2);
if (!url || !screenshot) {
  console.error("usage: node play.test.mjs URL SCREENSHOT.png");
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
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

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
  const hello = await page.evaluate(() => window.playState.hello);
  const pixels = () => page.evaluate(() => {
    const c = document.getElementById("view");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let h = 0;
    for (let i = 0; i < d.length; i += 7) h = (h * 31 + d[i]) >>> 0;
    return h;
  });
  const idle = await page.evaluate(() => ({ ...window.playState.status, time: document.getElementById("time").textContent }));
  check(idle.mode === "idle", `idle before Space, got ${idle.mode}`);
  const idlePixels = await pixels();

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
  check((await pixels()) !== idlePixels, "the view changed");
  await page.screenshot({ path: screenshot });

  // Latest key wins: hold W, press ← too, the page sends look_left; release ←, back to forward.
  await page.keyboard.down("ArrowLeft");
  check((await page.evaluate(() => document.getElementById("action").textContent)) === "look_left", "← wins over W");
  await page.keyboard.up("ArrowLeft");
  check((await page.evaluate(() => document.getElementById("action").textContent)) === "forward", "W again after ←");

  // Measure the sustained frame rate over one second of play.
  const f0 = await page.evaluate(() => window.playState.frames);
  await sleep(1000);
  const f1 = await page.evaluate(() => ({ frames: window.playState.frames, fps: window.playState.status.fps }));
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

  console.log(JSON.stringify({
    ok: true,
    view: [hello.width, hello.height],
    frames_in_one_second: f1.frames - f0,
    server_fps: f1.fps,
    walking_score: Number(walking.score),
    episode,
  }));
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
