// The therapist console (docs/CONSOLE.md): the live exercise view, charts and controls over the
// state stream of `rehab serve`, the emergency stop, "play the patient" with the mouse, and the
// session browser.

import "./style.css";
import { ApiError, get, post, type Info, type State, type Vec } from "./api";
import { RollingChart } from "./charts";
import { loadSessions, openTrial } from "./sessions";
import { drawExercise, drawGrid, drawLive, Scale } from "./view";

const $ = <T extends HTMLElement>(id: string): T => document.getElementById(id) as T;

/** What the page displayed, for the end-to-end test's latency figures. */
interface DisplayStats {
  opened_ms: number; // page script start (Date.now())
  first_state_ms: number | null; // first state drawn
  first_running_ms: number | null; // first state drawn that shows a running exercise
  frames: number;
  max_lag_ms: number; // largest (display time - the tick's publish time)
  lags_ms: number[]; // the last 2000
  late: { at_ms: number; lag_ms: number }[]; // the frames drawn more than 50 ms late
  /** false while the test harness captures a screenshot (which stalls the page's rendering):
   * frames drawn then are not counted. */
  measuring: boolean;
  /** Where a task-plane point [m] is on screen (client pixels): for the test's mouse. */
  world_to_client: (x: Vec) => [number, number];
}

declare global {
  interface Window {
    __console: DisplayStats;
  }
}

const stats: DisplayStats = {
  opened_ms: Date.now(),
  first_state_ms: null,
  first_running_ms: null,
  frames: 0,
  max_lag_ms: 0,
  lags_ms: [],
  late: [],
  measuring: true,
  world_to_client: (x: Vec) => {
    const canvas = $<HTMLCanvasElement>("exercise-view");
    const r = canvas.getBoundingClientRect();
    const [px, py] = scale.px(x);
    return [r.left + (px * r.width) / canvas.width, r.top + (py * r.height) / canvas.height];
  },
};
window.__console = stats;

const TRAIL_S = 3;
/** While the mouse button is down the intended position is re-sent this often [ms] (the server
 * lets go after 1 s without one). */
const PATIENT_REPEAT_MS = 200;

let info: Info;
let scale: Scale;
let state: State | null = null;
const trail: { t: number; x: Vec }[] = [];
let charts: { error: RollingChart; force: RollingChart; command: RollingChart };

function message(text: string, error = false): void {
  const el = $("message");
  el.textContent = text;
  el.classList.toggle("error", error);
}

async function command(path: string, body?: object): Promise<void> {
  try {
    show(await post(path, body));
    message("");
  } catch (e) {
    message(e instanceof ApiError ? `${e.status}: ${e.message}` : String(e), true);
  }
}

function fmt(v: number, digits: number, unit: string): string {
  return `${v.toFixed(digits)} ${unit}`;
}

function norm(v: Vec): number {
  return Math.hypot(...v);
}

function redraw(): void {
  const canvas = $<HTMLCanvasElement>("exercise-view");
  const ctx = canvas.getContext("2d") as CanvasRenderingContext2D;
  drawGrid(ctx, scale);
  const exercise = state?.exercise ?? ($<HTMLSelectElement>("exercise").value || "clock");
  drawExercise(ctx, scale, info, exercise);
  if (state) {
    drawLive(
      ctx,
      scale,
      state,
      trail.map((p) => p.x),
      info,
    );
    canvas.dataset.cursorX = state.x[0].toFixed(5);
    canvas.dataset.cursorY = state.x[1].toFixed(5);
    canvas.dataset.tick = String(state.tick);
  }
}

let pending: State | null = null;
let frame_requested = false;
let frames_drawn = 0;

/** A state from the stream or a command's answer: into the charts now, onto the screen at the
 * next animation frame (only the newest one, so a stalled page catches up at once). */
function show(s: State): void {
  if ((state && s.tick <= state.tick) || (pending && s.tick <= pending.tick)) return;
  charts.error.push(s.t, [s.error_m * 1e3]);
  charts.force.push(s.t, [norm(s.force_n), norm(s.force_true_n)]);
  charts.command.push(s.t, [...s.command, ...s.current_a]);
  pending = s;
  if (!frame_requested) {
    frame_requested = true;
    requestAnimationFrame(() => {
      frame_requested = false;
      if (pending) draw(pending);
      pending = null;
      // One chart per frame at most, so no frame carries three redraws.
      const all = [charts.error, charts.force, charts.command];
      all[frames_drawn++ % all.length].render();
    });
  }
}

/** Draws a state and records how late it is shown. */
function draw(s: State): void {
  state = s;
  trail.push({ t: s.t, x: s.x });
  while (trail.length > 0 && trail[0].t < s.t - TRAIL_S) trail.shift();
  redraw();

  const run = $("run-state");
  run.dataset.running = String(s.running);
  run.dataset.exercise = s.exercise;
  run.textContent = s.fault
    ? "fault: torque off"
    : s.running
      ? s.exercise_t < 0
        ? `approaching the start of ${s.exercise}`
        : `running ${s.exercise}: ${s.exercise_t.toFixed(1)} / ${s.exercise_duration_s.toFixed(0)} s`
      : "stopped (holding)";
  run.className = s.fault ? "bad" : s.running ? "good" : "";

  const fault = $("fault");
  fault.classList.toggle("hidden", s.fault === null);
  fault.dataset.active = String(s.fault !== null);
  if (s.fault) {
    $("fault-cause").textContent = s.fault.cause; // the supervisor's text, with its time
    $("fault-torque").textContent = s.torque_off ? "torque off" : "safe state";
    fault.dataset.torqueOff = String(s.torque_off);
  }
  $<HTMLButtonElement>("start").disabled = s.running || s.fault !== null;
  $<HTMLButtonElement>("stop").disabled = !s.running;

  $("r-t").textContent = fmt(s.t, 2, "s");
  $("r-err").textContent = fmt(s.error_m * 1e3, 2, "mm");
  $("r-f").textContent = fmt(norm(s.force_n), 2, "N");
  $("r-ft").textContent = fmt(norm(s.force_true_n), 2, "N");

  const force_el = $("chart-force");
  force_el.dataset.recentTrue = charts.force.recent_max(1, 1.0).toFixed(3);
  force_el.dataset.recentEst = charts.force.recent_max(0, 1.0).toFixed(3);

  const now = Date.now();
  const lag = now - s.wall_time_ms;
  $("r-lag").textContent = fmt(lag, 0, "ms");
  if (!stats.measuring) return;
  stats.frames += 1;
  stats.max_lag_ms = Math.max(stats.max_lag_ms, lag);
  stats.lags_ms.push(lag);
  if (stats.lags_ms.length > 2000) stats.lags_ms.shift();
  if (lag > 50 && stats.late.length < 100) stats.late.push({ at_ms: now, lag_ms: lag });
  stats.first_state_ms ??= now;
  if (s.running && stats.first_running_ms === null) stats.first_running_ms = now;
}

function connect(): void {
  const source = new EventSource("/api/stream");
  source.onopen = () => {
    $("link").textContent = "live";
    $("link").className = "good";
  };
  source.onmessage = (ev: MessageEvent<string>) => show(JSON.parse(ev.data) as State);
  source.onerror = () => {
    $("link").textContent = "connection lost: retrying";
    $("link").className = "bad";
  };
}

function setupControls(): void {
  const fill = (id: string, names: string[]) => {
    const sel = $<HTMLSelectElement>(id);
    for (const n of names) sel.add(new Option(n, n));
  };
  fill("device", [info.device]);
  $("device").title = "the device of this server: start `rehab serve --device NAME` for another";
  fill(
    "exercise",
    info.exercises.map((e) => e.name),
  );
  fill(
    "controller",
    info.controllers.map((c) => c.name),
  );
  info.controllers.forEach((c, i) => {
    ($<HTMLSelectElement>("controller").options[i] as HTMLOptionElement).title = c.law;
  });
  for (const [id, r] of [
    ["kp", info.kp],
    ["kd", info.kd],
  ] as const) {
    const input = $<HTMLInputElement>(id);
    input.min = String(r.min);
    input.max = String(r.max);
    input.value = String(r.default);
    $(`${id}-range`).textContent = ` ${r.min} to ${r.max}`;
  }
  $<HTMLSelectElement>("exercise").addEventListener("change", redraw);
  $("start").addEventListener("click", () =>
    command("/api/start", {
      exercise: $<HTMLSelectElement>("exercise").value,
      controller: $<HTMLSelectElement>("controller").value,
      kp: Number($<HTMLInputElement>("kp").value),
      kd: Number($<HTMLInputElement>("kd").value),
    }),
  );
  $("stop").addEventListener("click", () => command("/api/stop"));
  $("estop").addEventListener("click", () => command("/api/estop"));
  $("reset").addEventListener("click", () => command("/api/reset"));
  $("chart-command-title").textContent =
    info.command_unit === "A" ? "Motor currents [A]: command and measured" : `Command [${info.command_unit}]`;
}

/** Play the patient: while the mouse button is down over the view, the simulated person's
 * intended hand position follows the pointer. */
function setupPatient(): void {
  const canvas = $<HTMLCanvasElement>("exercise-view");
  let target: Vec | null = null;
  let timer: number | undefined;
  const clamp = (x: Vec): Vec =>
    x.map((v, i) => Math.min(info.workspace.max[i], Math.max(info.workspace.min[i], v)));
  const send = () => {
    if (target) void command("/api/patient", { x: target });
  };
  canvas.addEventListener("pointerdown", (ev) => {
    canvas.setPointerCapture(ev.pointerId);
    target = clamp(scale.world(ev.offsetX, ev.offsetY));
    send();
    timer = window.setInterval(send, PATIENT_REPEAT_MS);
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!target) return;
    target = clamp(scale.world(ev.offsetX, ev.offsetY));
    send();
  });
  const release = () => {
    if (!target) return;
    target = null;
    window.clearInterval(timer);
    void command("/api/patient", { x: null });
  };
  canvas.addEventListener("pointerup", release);
  canvas.addEventListener("pointercancel", release);
}

function setupTabs(): void {
  const tabs = [
    ["tab-live", "view-live"],
    ["tab-sessions", "view-sessions"],
  ] as const;
  for (const [tab, view] of tabs)
    $(tab).addEventListener("click", () => {
      for (const [t, v] of tabs) {
        $(t).classList.toggle("active", t === tab);
        $(v).classList.toggle("hidden", v !== view);
      }
      if (view === "view-sessions") void refreshSessions();
    });
  $("refresh-sessions").addEventListener("click", () => void refreshSessions());
}

async function refreshSessions(): Promise<void> {
  try {
    await loadSessions(info, (id) => void openTrial(info, id).catch((e) => message(String(e), true)));
  } catch (e) {
    $("sessions-note").textContent = `cannot read the records: ${String(e)}`;
  }
}

async function main(): Promise<void> {
  info = await get<Info>("/api/info");
  $("device-name").textContent = `${info.device}, ${(1 / info.control_period_s).toFixed(0)} Hz control`;
  scale = new Scale($<HTMLCanvasElement>("exercise-view"), info.workspace.min, info.workspace.max);
  charts = {
    error: new RollingChart($("chart-error"), [{ label: "|x_des - x| (simulation truth)", stroke: "#c2255c" }]),
    force: new RollingChart($("chart-force"), [
      { label: "estimate (motor currents)", stroke: "#1c64c8" },
      { label: "simulation truth", stroke: "#d9480f", dash: [5, 4] },
    ]),
    command: new RollingChart($("chart-command"), [
      ...info.joint_names.map((j, i) => ({ label: `cmd ${j}`, stroke: ["#1c64c8", "#2b8a3e", "#5f3dc4"][i % 3] })),
      ...info.joint_names.map((j, i) => ({
        label: `meas ${j}`,
        stroke: ["#74a9f0", "#8ccf9b", "#b197fc"][i % 3],
        dash: [4, 3],
      })),
    ]),
  };
  setupControls();
  setupPatient();
  setupTabs();
  redraw();
  // The static page (layout, empty charts) paints first; only then does the state come, so the
  // first state is not held back by the page's own first layout.
  await new Promise<void>((resolve) => requestAnimationFrame(() => requestAnimationFrame(() => resolve())));
  connect();
  show(await get<State>("/api/state"));
}

main().catch((e) => message(`cannot start the console: ${String(e)}`, true));
