"""Zollo et al. 2011 (the CBM-Motus paper), sec. 6.2, Fig. 9: the clock exercise on the CBM-Motus
under inverse-dynamics impedance control, the hand's path against the desired minimum-jerk path
and the targets P1 (centre) to P9; beside it the position error over time, whose mean per
target is the paper's Table 1 (docs/RESULTS.md, "Clock exercise, free motion").

From Python, with the same run the CLI's `rehab clock --device cbm-motus --seed N` does:

    /usr/bin/python3 python/examples/clock_figure.py --seed 3 --out clock_fig9.png

(with the package installed, or PYTHONPATH=build/python). Matplotlib draws with its Agg
backend: no display is needed.
"""

import argparse
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import rehab  # noqa: E402


def targets(params):
    """P1 (the centre) and P2..P9 clockwise from 12 o'clock, as the exercise places them."""
    clock = params["exercise"]["clock"]
    cx, cy = clock["centre_m"]
    r = clock["radius_m"]
    points = [(cx, cy)]
    for k in range(8):
        a = math.pi / 2 - k * math.pi / 4
        points.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return points


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cbm-motus")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="clock_fig9.png", help="PNG file to write")
    args = ap.parse_args(argv)

    result = rehab.run("clock", device=args.device, seed=args.seed)
    s = result["time_series"]["clock"]
    points = targets(rehab.device(args.device))

    fig, (ax_path, ax_err) = plt.subplots(1, 2, figsize=(11, 5))
    ax_path.plot(s["x_des_x"], s["x_des_y"], "k--", lw=1, label="desired (minimum jerk)")
    ax_path.plot(s["x_meas_x"], s["x_meas_y"], "b", lw=1, label="measured (encoders)")
    for k, (x, y) in enumerate(points):
        ax_path.plot(x, y, "ro", ms=5)
        ax_path.annotate("P%d" % (k + 1), (x, y), textcoords="offset points", xytext=(6, 6))
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.set_aspect("equal")
    ax_path.legend(loc="lower right", fontsize=8)
    ax_path.set_title("Clock exercise, %s, seed %d" % (args.device, args.seed))

    ax_err.plot(s["t"], 1000.0 * s["error_norm"], "b", lw=1)
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("position error [mm]")
    ax_err.set_title("mean %.2f mm, max %.2f mm (Zollo 2011 Table 1)"
                     % (1000.0 * result["mean_error_m"], 1000.0 * result["max_error_m"]))
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print("%s: mean error %.4f m over %d samples" % (args.out, result["mean_error_m"], len(s["t"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
