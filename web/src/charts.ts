// Time-series charts with uPlot: a rolling window of the live stream, and a fixed plot of a
// stored trial's series.

import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";

export interface SeriesSpec {
  label: string;
  stroke: string;
  dash?: number[];
}

function options(width: number, height: number, series: SeriesSpec[], x_label: string): uPlot.Options {
  return {
    width,
    height,
    legend: { show: true },
    cursor: { drag: { x: false, y: false } },
    scales: { x: { time: false } },
    axes: [{ label: x_label, size: 36 }, { size: 52 }],
    series: [
      { label: x_label },
      ...series.map((s) => ({
        label: s.label,
        stroke: s.stroke,
        width: 1.5,
        ...(s.dash ? { dash: s.dash } : {}),
      })),
    ],
  };
}

/** The last `window_s` seconds of the stream: push() takes every state, render() redraws at most
 * every `redraw_ms` (after the exercise view, so the charts never hold the view back). */
export class RollingChart {
  private readonly plot: uPlot;
  private readonly data: number[][];
  private last_draw = 0;

  constructor(
    readonly el: HTMLElement,
    series: SeriesSpec[],
    private readonly window_s = 10,
    private readonly redraw_ms = 100,
  ) {
    this.data = [[], ...series.map(() => [])];
    this.plot = new uPlot(options(el.clientWidth || 420, 170, series, "t [s]"), this.data as uPlot.AlignedData, el);
  }

  push(t: number, values: number[]): void {
    const [ts] = this.data;
    if (ts.length > 0 && t <= ts[ts.length - 1]) {
      // The simulation restarted its clock (never within one server run): start over.
      if (t < ts[ts.length - 1] - 1) this.data.forEach((d) => (d.length = 0));
      else return;
    }
    this.data[0].push(t);
    values.forEach((v, i) => this.data[i + 1].push(v));
    while (this.data[0].length > 0 && this.data[0][0] < t - this.window_s)
      this.data.forEach((d) => d.shift());
    this.el.dataset.points = String(this.data[0].length);
  }

  /** Redraws with the data pushed so far, at most every redraw_ms. */
  render(): void {
    const now = performance.now();
    if (now - this.last_draw < this.redraw_ms) return;
    this.last_draw = now;
    this.plot.setData(this.data as uPlot.AlignedData);
  }

  /** Largest |value| of series `i` within the last `seconds` of the window. */
  recent_max(i: number, seconds: number): number {
    const ts = this.data[0];
    const vs = this.data[i + 1];
    let m = 0;
    for (let k = ts.length - 1; k >= 0 && ts[k] >= ts[ts.length - 1] - seconds; --k)
      m = Math.max(m, Math.abs(vs[k]));
    return m;
  }
}

/** A stored trial's series against time. */
export function staticChart(el: HTMLElement, t: number[], series: SeriesSpec[], values: number[][]): uPlot {
  el.innerHTML = "";
  return new uPlot(options(el.clientWidth || 800, 200, series, "t [s]"), [t, ...values] as uPlot.AlignedData, el);
}
