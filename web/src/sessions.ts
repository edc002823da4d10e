// The session browser: the trials of the session store (GET /api/sessions), and one trial in
// full (GET /api/trials/<id>): its metrics, its path drawn to scale and its series plotted.

import { get, type Info, type SessionList, type TrialDetail } from "./api";
import { staticChart } from "./charts";
import { drawExercise, drawGrid, Scale } from "./view";

const $ = <T extends HTMLElement>(id: string): T => document.getElementById(id) as T;

function num(v: unknown, scale = 1, digits = 2): string {
  return typeof v === "number" && Number.isFinite(v) ? (v * scale).toFixed(digits) : "-";
}

export async function loadSessions(info: Info, onOpen: (id: number) => void): Promise<void> {
  const list = await get<SessionList>("/api/sessions");
  const body = $("trials").querySelector("tbody") as HTMLTableSectionElement;
  body.innerHTML = "";
  $("sessions-note").textContent = list.recording
    ? ""
    : "This console records nothing (started with --no-db or REHAB_NO_DB).";
  const rows = list.sessions.flatMap((s) => s.trials.map((t) => ({ s, t })));
  rows.sort((a, b) => b.t.id - a.t.id);
  for (const { s, t } of rows) {
    const m = t.metrics ?? {};
    const tr = document.createElement("tr");
    tr.dataset.trialId = String(t.id);
    tr.className = "trial-row";
    const cells = [
      String(t.id),
      String(s.id),
      s.subject,
      t.experiment,
      t.controller,
      t.status,
      t.started_utc.replace("T", " ").replace("Z", ""),
      num(m["duration_s"], 1, 1),
      num(m["mean_error_m"], 1e3),
      num(m["max_error_m"], 1e3),
    ];
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c;
      tr.appendChild(td);
    }
    tr.addEventListener("click", () => onOpen(t.id));
    body.appendChild(tr);
  }
  void info;
}

function column(d: TrialDetail, name: string): number[] | undefined {
  const i = d.series.names.indexOf(name);
  return i >= 0 ? d.series.columns[i] : undefined;
}

export async function openTrial(info: Info, id: number): Promise<void> {
  const d = await get<TrialDetail>(`/api/trials/${id}`);
  const panel = $("trial-detail");
  panel.classList.remove("hidden");
  panel.dataset.trialId = String(id);
  $("trial-title").textContent = `Trial ${id}: ${d.experiment}, ${d.controller} (${d.status})`;

  const tbody = $("trial-metrics").querySelector("tbody") as HTMLTableSectionElement;
  tbody.innerHTML = "";
  for (const [k, v] of Object.entries(d.metrics ?? {})) {
    const tr = document.createElement("tr");
    const a = document.createElement("td");
    const b = document.createElement("td");
    a.textContent = k;
    b.textContent = typeof v === "number" ? String(Number(v.toPrecision(4))) : String(v);
    tr.append(a, b);
    tbody.appendChild(tr);
  }

  const axis = info.task_axes;
  const t = column(d, "t") ?? [];
  const xd = column(d, `x_des_${axis[0]}`);
  const yd = column(d, `x_des_${axis[1]}`);
  const xh = column(d, `x_${axis[0]}`);
  const yh = column(d, `x_${axis[1]}`);
  const canvas = $<HTMLCanvasElement>("trial-path");
  const ctx = canvas.getContext("2d") as CanvasRenderingContext2D;
  const s = new Scale(canvas, info.workspace.min, info.workspace.max);
  drawGrid(ctx, s);
  const exercise = String(d.metrics?.["exercise"] ?? "clock");
  drawExercise(ctx, s, info, exercise);
  const line = (xs: number[] | undefined, ys: number[] | undefined, color: string) => {
    if (!xs || !ys) return;
    ctx.strokeStyle = color;
    ctx.lineWidth = 2;
    ctx.beginPath();
    xs.forEach((x, i) => {
      const [px, py] = s.px([x, ys[i]]);
      if (i === 0) ctx.moveTo(px, py);
      else ctx.lineTo(px, py);
    });
    ctx.stroke();
  };
  line(xd, yd, "#2b8a3e");
  line(xh, yh, "#1c64c8");

  const err = (column(d, "error_norm") ?? []).map((v) => v * 1e3);
  staticChart($("trial-error"), t, [{ label: "|x_des - x| (simulation truth)", stroke: "#c2255c" }], [err]);
  const norm = (a: string, b: string) => {
    const u = column(d, a) ?? [];
    const w = column(d, b) ?? [];
    return u.map((v, i) => Math.hypot(v, w[i] ?? 0));
  };
  staticChart(
    $("trial-force"),
    t,
    [
      { label: "estimate (motor currents)", stroke: "#1c64c8" },
      { label: "simulation truth", stroke: "#d9480f", dash: [5, 4] },
    ],
    [norm(`f_est_${axis[0]}`, `f_est_${axis[1]}`), norm(`f_ext_true_${axis[0]}`, `f_ext_true_${axis[1]}`)],
  );
  panel.dataset.rows = String(t.length);
}
