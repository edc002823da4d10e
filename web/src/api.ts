// The HTTP contract of `rehab serve` (docs/CONSOLE.md), as the page uses it.

export type Vec = number[];

export interface Fault {
  cause: string;
  emergency_stop: boolean;
  t: number;
  estop_latency_s?: number;
}

/** GET /api/state and each event of GET /api/stream. */
export interface State {
  t: number; // simulated time [s]
  device: string;
  exercise: string;
  running: boolean;
  fault: Fault | null;
  x: Vec; // handle, forward kinematics of the encoders [m]
  force_n: Vec; // hand force estimated from motor currents [N]
  force_true_n: Vec; // hand force, simulation truth (display only) [N]
  x_des: Vec; // reference [m]
  x_patient: Vec | null; // the simulated person's intended hand position [m]
  ball: { z_m: number; paddle_m: number; last_apex_m: number; impacts: number } | null; // game heights
  error_m: number;
  controller: string;
  kp: number;
  kd: number;
  exercise_t: number;
  exercise_duration_s: number;
  command: Vec; // after the supervisor, in info.command_unit
  current_a: Vec;
  torque_off: boolean;
  trial_id: number | null;
  trials_saved: number;
  tick: number;
  wall_time_ms: number; // server clock when the tick published it
}

export interface Range {
  min: number;
  max: number;
  default: number;
  unit: string;
}

/** GET /api/info */
export interface Info {
  device: string;
  dofs: number;
  task_axes: string;
  joint_names: string[];
  control_period_s: number;
  command_unit: string;
  workspace: { min: Vec; max: Vec };
  clock: { centre: Vec; radius: number; points: Vec[] };
  circle: { centre: Vec; radius: number };
  /** The ball game: game height = (handle height - centre) x scale. */
  ball: { centre: Vec; scale: number; target_height_m: number; drop_height_m: number };
  exercises: { name: string; duration_s: number }[];
  controllers: { name: string; law: string }[];
  kp: Range;
  kd: Range;
  max_interaction_force_n: number;
  recording: boolean;
}

export interface TrialSummary {
  id: number;
  experiment: string;
  device: string;
  controller: string;
  seed: string;
  status: string;
  started_utc: string;
  ended_utc: string | null;
  metrics: Record<string, unknown> | null;
}

export interface SessionList {
  recording: boolean;
  sessions: { id: number; subject: string; day_utc: string; trials: TrialSummary[] }[];
}

export interface TrialDetail {
  id: number;
  experiment: string;
  controller: string;
  status: string;
  metrics: Record<string, unknown> | null;
  series: { names: string[]; units: string[]; columns: number[][] };
  [key: string]: unknown;
}

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
  ) {
    super(message);
  }
}

async function parse<T>(res: Response): Promise<T> {
  const body: unknown = await res.json();
  if (!res.ok) {
    const msg =
      typeof body === "object" && body !== null && "error" in body
        ? String((body as { error: unknown }).error)
        : res.statusText;
    throw new ApiError(res.status, msg);
  }
  return body as T;
}

export async function get<T>(path: string): Promise<T> {
  return parse<T>(await fetch(path, { cache: "no-store" }));
}

/** A command: 200 answers the new state. */
export async function post(path: string, body?: object): Promise<State> {
  const res = await fetch(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: body === undefined ? "" : JSON.stringify(body),
  });
  return parse<State>(res);
}
