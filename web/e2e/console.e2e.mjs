// End-to-end test of the therapist console (docs/CONSOLE.md, "Tests"), run by CTest as
// console_e2e: starts `rehab serve --port 0` with a database of its own (an argument vector, no
// shell), drives Debian's Chromium headless through playwright-core, and stops the server at
// the end, also on failure. It loads the page, starts the clock exercise and sees the cursor
// move along the path, drags as the patient and sees the force chart respond, presses the
// emergency stop and sees the page and GET /api/state report the fault with torque off, checks
// that malformed, out-of-range and foreign-origin commands are refused and change nothing,
// resets, runs circle tracking and the ball game, and opens the finished trials in the session
// browser. The only
// timed figures are the issue's: the page shows a running exercise within 2 s of opening it,
// the displayed state is never more than 100 ms behind the simulation (from the tick's publish
// time stamp to the moment the page drew it), and the emergency stop reaches the supervisor
// within one control period of the server receiving it.
//
//   node web/e2e/console.e2e.mjs --rehab build/bin/rehab --work build/e2e [--screenshots docs]

import { spawn } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { chromium } from "playwright-core";

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith("--") ? [...acc, [a.slice(2), all[i + 1]]] : acc), []),
);
if (!args.rehab || !args.work) {
  console.error("usage: console.e2e.mjs --rehab PATH --work DIR [--screenshots DIR]");
  process.exit(2);
}
const work = path.resolve(args.work);
const shots = path.resolve(args.screenshots ?? work);
fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
fs.mkdirSync(shots, { recursive: true });

const CHROMIUM_FLAGS = [
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  // A page that is never shown on a screen must still render at full rate.
  "--disable-renderer-backgrounding",
  "--disable-background-timer-throttling",
];
const HANG_TIMEOUT_MS = 150_000; // a hung server or browser fails the test, never blocks CTest
const started = Date.now();
const figures = {};
let server = null;
let context = null;
let serverLog = "";

let opened = Date.now(); // when the page was opened (the test's time origin in its log)

function check(cond, what) {
  if (!cond) throw new Error(`check failed: ${what}`);
  console.log(`ok - ${what} [${Date.now() - opened} ms]`);
}

async function waitFor(what, fn, timeoutMs = 10_000, everyMs = 50) {
  const until = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > until) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

function startServer() {
  const db = path.join(work, "sessions.db");
  server = spawn(args.rehab, ["serve", "--port", "0", "--db", db, "--seed", "1"], {
    stdio: ["ignore", "pipe", "pipe"],
    env: { ...process.env, XDG_DATA_HOME: work },
  });
  server.stderr.on("data", (d) => (serverLog += d));
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error("the server printed no URL within 90 s")), 90_000);
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/rehab serve: (http:\/\/\S+)/);
      if (m) {
        clearTimeout(timer);
        resolve(m[1].replace(/\/$/, ""));
      }
    });
    server.on("exit", (code) => reject(new Error(`rehab serve exited (${code}) before it listened`)));
  });
}

async function stopServer() {
  if (!server || server.exitCode !== null) return;
  const exited = new Promise((r) => server.once("exit", r));
  server.kill("SIGTERM");
  const timer = setTimeout(() => server.kill("SIGKILL"), 5000);
  await exited;
  clearTimeout(timer);
}

// A screenshot stalls the page's rendering while Chromium captures it: the frames drawn meanwhile
// are the harness's delay, not the console's, and are not counted.
async function screenshot(page, options) {
  await page.evaluate(() => (window.__console.measuring = false));
  await page.screenshot(options);
  await page.evaluate(() => (window.__console.measuring = true));
}

async function api(base, p, init) {
  const res = await fetch(base + p, init);
  return { status: res.status, body: await res.json() };
}

// Distance from point p to the segment a-b [m].
function toSegment(p, a, b) {
  const d = [b[0] - a[0], b[1] - a[1]];
  const u = Math.max(0, Math.min(1, ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / (d[0] ** 2 + d[1] ** 2)));
  return Math.hypot(p[0] - a[0] - u * d[0], p[1] - a[1] - u * d[1]);
}

async function run() {
  const base = await startServer();
  console.log(`server at ${base}`);
  const info = (await api(base, "/api/info")).body;
  const period = info.control_period_s;

  context = await chromium.launchPersistentContext(path.join(work, "chromium-profile"), {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport: { width: 1280, height: 1000 },
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on("pageerror", (e) => console.error(`page error: ${e.message}`));

  // --- load the page, start the clock exercise -------------------------------------------
  opened = Date.now();
  await page.goto(base + "/");
  await page.waitForSelector("#exercise-view[data-tick]");
  await page.click("#start");
  await page.waitForSelector('#run-state[data-running="true"]');
  const stats0 = await page.evaluate(() => window.__console);
  figures.first_state_after_open_ms = stats0.first_state_ms - opened;
  figures.running_shown_after_open_ms = stats0.first_running_ms - opened;
  check(figures.running_shown_after_open_ms < 2000, `running exercise shown ${figures.running_shown_after_open_ms} ms after opening (< 2000)`);

  // --- the cursor moves along the path: out from P1 towards P2 -------------------------------
  const [p1, p2] = info.clock.points;
  const samples = [];
  await waitFor("the exercise proper (after the approach)", async () => (await api(base, "/api/state")).body.exercise_t > 0.2, 10_000);
  // Until the move out to P2 has ended (2 s of the exercise), whatever the machine's speed.
  for (;;) {
    const c = await page.$eval("#exercise-view", (el) => [Number(el.dataset.cursorX), Number(el.dataset.cursorY)]);
    samples.push(c);
    if ((await api(base, "/api/state")).body.exercise_t > 2.2 && samples.length > 5) break;
    await page.waitForTimeout(80);
  }
  const travelled = Math.hypot(samples.at(-1)[0] - samples[0][0], samples.at(-1)[1] - samples[0][1]);
  const offPath = Math.max(...samples.map((c) => toSegment(c, p1, p2)));
  figures.cursor_travel_m = travelled;
  figures.cursor_max_off_path_m = offPath;
  check(travelled > 0.03, `the cursor moved ${(travelled * 1e3).toFixed(1)} mm towards P2`);
  check(offPath < 0.005, `the cursor stayed within ${(offPath * 1e3).toFixed(2)} mm of the path P1-P2 (< 5 mm)`);

  // --- drag as the patient: the force chart responds -----------------------------------------
  const quiet = Number(await page.$eval("#chart-force", (el) => el.dataset.recentTrue));
  const handle = (await api(base, "/api/state")).body.x;
  const grab = await page.evaluate((x) => window.__console.world_to_client(x), [handle[0] + 0.04, handle[1]]);
  await page.mouse.move(grab[0], grab[1]);
  await page.mouse.down();
  for (let k = 0; k < 10; ++k) {
    await page.mouse.move(grab[0] + k, grab[1]);
    await page.waitForTimeout(120);
  }
  const st = (await api(base, "/api/state")).body;
  check(Array.isArray(st.x_patient), "the server holds the patient's intended position while the mouse is down");
  await screenshot(page, { path: path.join(shots, "console-live.png") });
  const pulled = Number(await page.$eval("#chart-force", (el) => el.dataset.recentTrue));
  const pulledEst = Number(await page.$eval("#chart-force", (el) => el.dataset.recentEst));
  await page.mouse.up();
  figures.force_before_drag_n = quiet;
  figures.force_true_during_drag_n = pulled;
  figures.force_est_during_drag_n = pulledEst;
  check(pulled > quiet + 1.0, `the force chart responded: simulation-truth force ${pulled.toFixed(2)} N during the drag, ${quiet.toFixed(2)} N before`);
  await waitFor("the patient to let go", async () => (await api(base, "/api/state")).body.x_patient === null, 3000);

  // --- emergency stop ---------------------------------------------------------------------------
  await page.click("#estop");
  await page.waitForSelector('#fault[data-active="true"]');
  const faulted = (await api(base, "/api/state")).body;
  check(faulted.fault !== null && faulted.fault.emergency_stop, `GET /api/state reports the fault: ${faulted.fault?.cause}`);
  check(faulted.torque_off && faulted.command.every((v) => v === 0), "torque off: every command is zero");
  check(faulted.running === false, "the exercise stopped with the fault");
  check((await page.$eval("#fault", (el) => el.dataset.torqueOff)) === "true", "the page shows the fault with torque off");
  figures.estop_latency_ms = faulted.fault.estop_latency_s * 1e3;
  figures.estop_ticks = faulted.fault.estop_ticks;
  // Within one control period: the first tick that read commands after the receipt tripped the
  // supervisor (the delay in ms is reported; the loop's own wake-up jitter adds to it).
  check(faulted.fault.estop_ticks >= 0 && faulted.fault.estop_ticks <= 1, `the e-stop reached the supervisor in the first control tick after the server received it (${faulted.fault.estop_ticks} tick, ${(faulted.fault.estop_latency_s * 1e3).toFixed(2)} ms; period ${period * 1e3} ms)`);
  await screenshot(page, { path: path.join(shots, "console-fault.png") });

  // --- refused commands change nothing --------------------------------------------------------
  const json = { "Content-Type": "application/json" };
  const bad = await api(base, "/api/start", { method: "POST", headers: json, body: JSON.stringify({ exercise: "clock", controller: "impedance", kp: 1e6, kd: 10 }) });
  check(bad.status === 400 && /kp/.test(bad.body.error), `out-of-range kp refused: 400 ${bad.body.error}`);
  const malformed = await api(base, "/api/patient", { method: "POST", headers: json, body: "{x:" });
  check(malformed.status === 400 && malformed.body.error, `malformed body refused: 400 ${malformed.body.error}`);
  const foreign = await api(base, "/api/reset", { method: "POST", headers: { ...json, Origin: "http://attacker.example" }, body: "" });
  check(foreign.status === 403, "a request from another origin is refused: 403");
  const after = (await api(base, "/api/state")).body;
  check(after.fault !== null && after.running === false && after.kp === faulted.kp, "the refused commands changed nothing (fault latched, not running, same gains)");

  // --- reset once the handle is at rest --------------------------------------------------------
  await waitFor("the reset to be accepted", async () => {
    await page.click("#reset");
    await page.waitForTimeout(300);
    return (await api(base, "/api/state")).body.fault === null;
  }, 15_000, 200);
  await page.waitForSelector('#fault[data-active="false"]', { state: "attached" });
  check(true, "reset: the fault is cleared on the page and the server");

  // --- circle tracking, stopped after a few seconds --------------------------------------------
  await page.selectOption("#exercise", "circle");
  await page.click("#start");
  await page.waitForSelector('#run-state[data-exercise="circle"][data-running="true"]');
  await waitFor("the circle under way", async () => (await api(base, "/api/state")).body.exercise_t > 2.5, 15_000);
  await screenshot(page, { path: path.join(shots, "console-circle.png") });
  await page.click("#stop");
  await page.waitForSelector('#run-state[data-running="false"]');

  // --- the ball game: the patient bounces the ball with the handle -----------------------------
  await page.selectOption("#exercise", "ball");
  await page.click("#start");
  await page.waitForSelector('#run-state[data-exercise="ball"][data-running="true"]');
  await waitFor("the game under way", async () => (await api(base, "/api/state")).body.ball !== null, 15_000);
  const centre = info.ball.centre;
  const low = await page.evaluate((x) => window.__console.world_to_client(x), [centre[0], centre[1] - 0.02]);
  const high = await page.evaluate((x) => window.__console.world_to_client(x), [centre[0], centre[1] + 0.06]);
  await page.mouse.move(low[0], low[1]);
  await page.mouse.down();
  for (let k = 0; k < 12; ++k) {
    const [x, y] = k % 2 ? low : high;
    await page.mouse.move(x, y, { steps: 4 });
    await page.waitForTimeout(200);
  }
  const game = (await api(base, "/api/state")).body.ball;
  await screenshot(page, { path: path.join(shots, "console-ball.png") });
  await page.mouse.up();
  check(game.impacts >= 1, `the ball game runs: ${game.impacts} hits, last apex ${game.last_apex_m.toFixed(2)} m`);
  await page.click("#stop");
  await page.waitForSelector('#run-state[data-running="false"]');
  await waitFor("three trials stored", async () => (await api(base, "/api/state")).body.trials_saved >= 3, 10_000);

  // --- latency over everything displayed so far ------------------------------------------------
  const stats = await page.evaluate(() => window.__console);
  const lags = [...stats.lags_ms].sort((a, b) => a - b);
  figures.frames = stats.frames;
  figures.lag_p50_ms = lags[Math.floor(lags.length * 0.5)];
  figures.lag_p99_ms = lags[Math.min(lags.length - 1, Math.ceil(lags.length * 0.99) - 1)];
  figures.lag_max_ms = stats.max_lag_ms;
  figures.late_frames = stats.late.map((f) => [f.at_ms - opened, Math.round(f.lag_ms)]);
  check(stats.frames > 100, `${stats.frames} states displayed`);
  check(stats.max_lag_ms < 100, `the displayed state was never more than 100 ms behind the simulation (max ${stats.max_lag_ms} ms, p99 ${figures.lag_p99_ms} ms)`);

  // --- the session browser ---------------------------------------------------------------------
  await page.click("#tab-sessions");
  await page.waitForSelector("tr.trial-row");
  const rows = await page.$$eval("tr.trial-row", (trs) => trs.map((tr) => [...tr.children].map((td) => td.textContent)));
  check(rows.length >= 3, `the session browser lists ${rows.length} trials`);
  const faultRow = rows.find((r) => r[3] === "serve clock");
  check(faultRow && faultRow[5] === "safety-stop", "the clock trial ended by the e-stop is stored as safety-stop");
  const circleRow = rows.find((r) => r[3] === "serve circle");
  check(circleRow && circleRow[5] === "complete", "the stopped circle trial is stored as complete");
  await page.click(`tr.trial-row[data-trial-id="${faultRow[0]}"]`);
  await page.waitForSelector(`#trial-detail[data-trial-id="${faultRow[0]}"][data-rows]`);
  const detailRows = Number(await page.$eval("#trial-detail", (el) => el.dataset.rows));
  const title = await page.textContent("#trial-title");
  check(detailRows > 50 && /serve clock/.test(title), `the finished trial opens: ${title} (${detailRows} samples plotted)`);
  const metricsText = await page.textContent("#trial-metrics");
  check(/mean_error_m/.test(metricsText) && /emergency stop/.test(metricsText), "its metrics and fault are shown");
  await screenshot(page, { path: path.join(shots, "console-sessions.png"), fullPage: true });
}

const hang = setTimeout(() => {
  console.error(`console_e2e: no result after ${HANG_TIMEOUT_MS / 1000} s`);
  server?.kill("SIGKILL");
  process.exit(1);
}, HANG_TIMEOUT_MS);

let failed = false;
try {
  await run();
} catch (e) {
  failed = true;
  console.error(`FAIL: ${e.stack ?? e}`);
  console.error(`server stderr:\n${serverLog}`);
} finally {
  await context?.close().catch(() => {});
  await stopServer();
  clearTimeout(hang);
}
figures.e2e_seconds = (Date.now() - started) / 1000;
console.log(`figures ${JSON.stringify(figures)}`);
process.exit(failed ? 1 : 0);
