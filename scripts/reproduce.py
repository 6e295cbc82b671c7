"""Regenerate docs/img/*.png and the tables of docs/reproduction.md from the paper's scenarios.

    python scripts/reproduce.py [--img docs/img] [--json docs/reproduction.json]

Prints markdown tables (paper vs ours; dt halving) and writes small PNGs. Deterministic.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np

from ringleader.report.metrics import closed_form_radius, formation_error_series, formation_shape
from ringleader.report.output import run_metrics
from ringleader.report.plot import plot_small
from ringleader.scenario import load_scenario
from ringleader.sim import simulate

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper"
NAMES = ["example1", "example2", "example2_traditional", "scenario1", "scenario2", "scenario3"]


def shape_at(res, t):
    ids, pos, vel, st = res.traj.at(t)
    return formation_shape(ids, pos, st, res.scenario.leader is not None)


def max_err(res, a, b):
    t, e = formation_error_series(res.traj)
    m = (t >= a) & (t <= b)
    return float(np.max(e[m]))


def fmt(xs, n=3):
    return ", ".join(f"{x:.{n}f}" for x in xs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--img", default=str(ROOT / "docs" / "img"))
    ap.add_argument("--json", default=str(ROOT / "docs" / "reproduction.json"))
    args = ap.parse_args()
    img = pathlib.Path(args.img)
    img.mkdir(parents=True, exist_ok=True)
    runs = {n: simulate(load_scenario(PAPER / f"{n}.toml")) for n in NAMES}
    report: dict = {}
    for n, r in runs.items():
        s = r.scenario
        plot_small(r.traj, img / f"{n}.png", dpi=90, title=f"{n} (t = 0 .. {r.t_end:g})",
                   obstacles=[(o.center, o.half_size) for o in s.obstacles],
                   ra=s.avoidance.ra if s.avoidance else None,
                   events=[(e["t"], f"{e['action']} {e['robot']}") for e in r.events],
                   has_leader=s.leader is not None)
        report[n] = run_metrics(r)

    R1 = closed_form_radius(4, 3.0, 1.0, 0.15, 10.0)
    R4 = closed_form_radius(4, 3.0, 100.0, 10.0, 10.0)
    R3 = closed_form_radius(3, 3.0, 100.0, 10.0, 10.0)
    rows = []
    e1 = report["example1"]
    rows.append(("Example 1 (Fig. 1)", "square; side 4.24 = 2 alpha sin(pi/4) (the R = alpha idealisation)",
                 f"square, R = {e1['final_radius_mean']:.5f}, sides {fmt(e1['final_sides'], 4)}",
                 f"closed form R = {R1:.5f}, side {2 * R1 * math.sin(math.pi / 4):.4f}: ours within "
                 f"{max(abs(x / (2 * R1 * math.sin(math.pi / 4)) - 1) for x in e1['final_sides']):.1e}; "
                 f"the paper's 4.24 is {4.3568 / 4.2426 - 1:.1%} short of it"))
    e2 = runs["example2"].traj.at(runs["example2"].t_end)
    rows.append(("Example 2 (Fig. 4), rotational", "both robots pass the obstacle",
                 f"both past it; final positions {np.round(e2[1], 2).tolist()}; least clearance "
                 f"{report['example2']['min_clearance'][0]:.3f}", "same outcome"))
    e2t = runs["example2_traditional"].traj.at(runs["example2_traditional"].t_end)
    k = list(e2t[0]).index(2)
    rows.append(("Example 2, traditional field (dashed)", "the head-on robot sticks in a local minimum",
                 f"robot 2 at rest at {np.round(e2t[1][k], 3).tolist()}, speed "
                 f"{np.linalg.norm(e2t[2][k]):.1e}", "same outcome"))
    s1 = report["scenario1"]
    rows.append(("Scenario 1 (Fig. 5), t = 50", "square, side 4.24, 'negligible errors'",
                 f"sides {fmt(s1['final_sides'])}, mean {s1['final_side_mean']:.3f}, spread "
                 f"{s1['final_side_spread']:.1%}; max error over t in [10, 50]: "
                 f"{max_err(runs['scenario1'], 10, 50):.1%}",
                 f"at-rest closed form side {2 * R4 * math.sin(math.pi / 4):.3f}; the moving square is "
                 "sheared by a few per cent (see below)"))
    s2 = report["scenario2"]
    rows.append(("Scenario 2 (Fig. 6)", "square becomes a triangle when robot 4 fails",
                 f"triangle of {s2['final_active_ids']}: sides {fmt(s2['final_sides'])}, spread "
                 f"{s2['final_side_spread']:.1%}", f"at-rest closed form side "
                 f"{2 * R3 * math.sin(math.pi / 3):.3f}; failure time not given (we use t = 10)"))
    s3 = report["scenario3"]
    rows.append(("Scenario 3 (Fig. 7)", "no contact with the obstacle; formation rebuilt after it",
                 f"least clearance {s3['min_clearance'][0]:.3f}; max error in [20, 50] "
                 f"{max_err(runs['scenario3'], 20, 50):.0%}, in [70, 120] "
                 f"{max_err(runs['scenario3'], 70, 120):.1%}; final sides {fmt(s3['final_sides'])}",
                 f"same outcome; but two robots came within {s3['min_pair_distance']:.3f} of each "
                 "other inside the active region (the frozen formation force of (22) holds the "
                 "charges' push constant there)"))
    print("| case | paper | ours | difference / reading |\n|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")

    print("\n| case | dt vs dt/2 | largest relative change of a final side | largest change of a final position |")
    print("|---|---|---|---|")
    conv = {}
    for n in NAMES:
        scn = load_scenario(PAPER / f"{n}.toml")
        prev = None
        for dt in (0.002, 0.001, 0.0005):
            r = simulate(scn, dt=dt)
            ids, pos, _, st = r.traj.at(r.t_end)
            sides = shape_at(r, r.t_end).sides
            if prev is not None:
                ds = float(np.max(np.abs(prev[0] - sides) / sides)) if sides.size else 0.0
                dp = float(np.max(np.abs(prev[1] - pos)))
                conv[f"{n}:{prev[2]}->{dt}"] = {"side_rel": ds, "pos_abs": dp}
                print(f"| {n} | {prev[2]:g} vs {dt:g} | {ds:.1e} | {dp:.1e} |")
            prev = (sides, pos, dt)
    report["_convergence"] = conv
    pathlib.Path(args.json).write_text(json.dumps(report, indent=1, sort_keys=True, allow_nan=False) + "\n")


if __name__ == "__main__":
    main()
