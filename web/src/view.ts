// The exercise view, drawn to scale: the workspace of the task plane with a 5 cm grid, the
// exercise's targets and desired path, the reference, the handle as a cursor with its recent
// trail, and the simulated person's intended hand position while the mouse plays the patient.

import type { Info, State, Vec } from "./api";

/** World [m] <-> canvas [px] with one scale on both axes (+y up). */
export class Scale {
  readonly px_per_m: number;
  private readonly ox: number;
  private readonly oy: number;

  constructor(
    readonly canvas: HTMLCanvasElement,
    readonly min: Vec,
    readonly max: Vec,
    margin_px = 24,
  ) {
    const w = canvas.width - 2 * margin_px;
    const h = canvas.height - 2 * margin_px;
    this.px_per_m = Math.min(w / (max[0] - min[0]), h / (max[1] - min[1]));
    this.ox = margin_px + (w - this.px_per_m * (max[0] - min[0])) / 2;
    this.oy = margin_px + (h - this.px_per_m * (max[1] - min[1])) / 2;
  }
  px(x: Vec): [number, number] {
    return [
      this.ox + (x[0] - this.min[0]) * this.px_per_m,
      this.oy + (this.max[1] - x[1]) * this.px_per_m,
    ];
  }
  /** Canvas pixel (CSS pixels of the element) -> world [m]. */
  world(cx: number, cy: number): Vec {
    const sx = this.canvas.width / this.canvas.clientWidth;
    const sy = this.canvas.height / this.canvas.clientHeight;
    return [
      this.min[0] + (cx * sx - this.ox) / this.px_per_m,
      this.max[1] - (cy * sy - this.oy) / this.px_per_m,
    ];
  }
}

const COLORS = {
  grid: "#e6e8eb",
  border: "#9aa3ad",
  path: "#b9c2cc",
  target: "#5b6b7a",
  ref: "#2b8a3e",
  handle: "#1c64c8",
  trail: "rgba(28,100,200,0.35)",
  patient: "#d9480f",
};

export function drawGrid(ctx: CanvasRenderingContext2D, s: Scale): void {
  ctx.clearRect(0, 0, s.canvas.width, s.canvas.height);
  ctx.lineWidth = 1;
  ctx.strokeStyle = COLORS.grid;
  const step = 0.05;
  for (let x = Math.ceil(s.min[0] / step) * step; x <= s.max[0] + 1e-9; x += step) {
    const [a, b] = [s.px([x, s.min[1]]), s.px([x, s.max[1]])];
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.stroke();
  }
  for (let y = Math.ceil(s.min[1] / step) * step; y <= s.max[1] + 1e-9; y += step) {
    const [a, b] = [s.px([s.min[0], y]), s.px([s.max[0], y])];
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.stroke();
  }
  const [x0, y0] = s.px([s.min[0], s.max[1]]);
  const [x1, y1] = s.px([s.max[0], s.min[1]]);
  ctx.strokeStyle = COLORS.border;
  ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
  // Scale bar: 10 cm.
  const [bx, by] = s.px([s.min[0] + 0.01, s.min[1] + 0.012]);
  ctx.fillStyle = COLORS.target;
  ctx.fillRect(bx, by - 3, 0.1 * s.px_per_m, 3);
  ctx.font = "11px sans-serif";
  ctx.fillText("10 cm", bx, by - 6);
}

/** The exercise's fixed layout: the clock's targets and spokes, or the tracking circle. */
/** A game height [m] where it is drawn: over the handle's frame, game heights divided by the
 * game's scale, so the paddle sits at the handle. */
function gameY(info: Info, z: number): number {
  return info.ball.centre[1] + z / info.ball.scale;
}

export function drawExercise(
  ctx: CanvasRenderingContext2D,
  s: Scale,
  info: Info,
  exercise: string,
): void {
  ctx.lineWidth = 3;
  ctx.strokeStyle = COLORS.path;
  if (exercise === "ball") {
    const c = info.ball.centre;
    const [x0, yt] = s.px([c[0] - 0.12, gameY(info, info.ball.target_height_m)]);
    const [x1, yr] = s.px([c[0] + 0.12, gameY(info, 0)]);
    ctx.setLineDash([8, 5]);
    ctx.strokeStyle = COLORS.ref;
    ctx.beginPath();
    ctx.moveTo(x0, yt);
    ctx.lineTo(x1, yt);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.strokeStyle = COLORS.path;
    ctx.beginPath();
    ctx.moveTo(x0, yr);
    ctx.lineTo(x1, yr);
    ctx.stroke();
    ctx.fillStyle = COLORS.target;
    ctx.font = "12px sans-serif";
    ctx.fillText(`target ${info.ball.target_height_m} m (game)`, x1 + 6, yt + 4);
    ctx.fillText("paddle at rest", x1 + 6, yr + 4);
    const [lx, ly] = s.px([c[0] - 0.12, s.min[1] + 0.04]);
    ctx.fillText(`paddle height = ${info.ball.scale} x the handle's height above the centre`, lx, ly);
    return;
  }
  if (exercise === "circle") {
    const [cx, cy] = s.px(info.circle.centre);
    ctx.beginPath();
    ctx.arc(cx, cy, info.circle.radius * s.px_per_m, 0, 2 * Math.PI);
    ctx.stroke();
    const [tx, ty] = s.px([info.circle.centre[0], info.circle.centre[1] + info.circle.radius]);
    ctx.fillStyle = COLORS.target;
    ctx.beginPath();
    ctx.arc(tx, ty, 5, 0, 2 * Math.PI);
    ctx.fill();
    return;
  }
  const pts = info.clock.points;
  const [c0, c1] = s.px(pts[0]);
  for (const p of pts.slice(1)) {
    const [x, y] = s.px(p);
    ctx.beginPath();
    ctx.moveTo(c0, c1);
    ctx.lineTo(x, y);
    ctx.stroke();
  }
  ctx.font = "12px sans-serif";
  pts.forEach((p, i) => {
    const [x, y] = s.px(p);
    ctx.fillStyle = COLORS.target;
    ctx.beginPath();
    ctx.arc(x, y, 0.01 * s.px_per_m, 0, 2 * Math.PI); // a 1 cm target
    ctx.fill();
    ctx.fillText(`P${i + 1}`, x + 10, y - 10);
  });
}

export function drawLive(
  ctx: CanvasRenderingContext2D,
  s: Scale,
  state: State,
  trail: Vec[],
  info: Info,
): void {
  if (state.ball) {
    const c = info.ball.centre;
    const [bx, by] = s.px([c[0], gameY(info, state.ball.z_m)]);
    const [p0, py] = s.px([c[0] - 0.04, gameY(info, state.ball.paddle_m)]);
    const [p1] = s.px([c[0] + 0.04, 0]);
    ctx.fillStyle = "#495057";
    ctx.fillRect(p0, py - 3, p1 - p0, 6); // the paddle
    ctx.fillStyle = COLORS.patient;
    ctx.beginPath();
    ctx.arc(bx, by - 9, 9, 0, 2 * Math.PI); // the ball, resting on the paddle at z = paddle
    ctx.fill();
    ctx.fillStyle = COLORS.target;
    ctx.font = "13px sans-serif";
    ctx.fillText(
      `hits ${state.ball.impacts}, last apex ${state.ball.last_apex_m.toFixed(2)} m`,
      s.px([c[0] - 0.12, 0])[0],
      s.px([0, gameY(info, info.ball.target_height_m)])[1] - 12,
    );
  }
  ctx.strokeStyle = COLORS.trail;
  ctx.lineWidth = 2;
  ctx.beginPath();
  trail.forEach((p, i) => {
    const [x, y] = s.px(p);
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  });
  ctx.stroke();

  const [rx, ry] = s.px(state.x_des);
  // The reference ring is drawn wider than a 1 cm target, which it sits on at every hold.
  ctx.strokeStyle = COLORS.ref;
  ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.arc(rx, ry, Math.max(12, 0.016 * s.px_per_m), 0, 2 * Math.PI);
  ctx.stroke();

  const [hx, hy] = s.px(state.x);
  if (state.x_patient) {
    const [px, py] = s.px(state.x_patient);
    ctx.strokeStyle = COLORS.patient;
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    ctx.moveTo(hx, hy);
    ctx.lineTo(px, py);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(px - 7, py - 7);
    ctx.lineTo(px + 7, py + 7);
    ctx.moveTo(px + 7, py - 7);
    ctx.lineTo(px - 7, py + 7);
    ctx.stroke();
  }
  ctx.fillStyle = state.fault ? "#c92a2a" : COLORS.handle;
  ctx.beginPath();
  ctx.arc(hx, hy, 7, 0, 2 * Math.PI);
  ctx.fill();
}
