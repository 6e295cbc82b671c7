"""The figures and numbers of docs/robots.md: Scenario 3 with the safety filter (centralized,
network mode without loss, with loss and latency), a unicycle team through Scenario 3, a team
past a hexagon.

    python scripts/robots.py [--img docs/img] [--json docs/robots.json] [--demo-only]

Prints a markdown table; writes docs/img/robots_*.png and the numbers as JSON. Deterministic
(the network runs are seeded). Then the demo scenario (scenarios/demo.toml: unicycles with the
safety layer) over seeds 1..10 of simulate's network mode, with point masses beside it: does it
form (metrics.json's formed after the last event), how close do two robots come. --demo-only:
that part alone (printed, not written).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import time

import numpy as np

from ringleader import _core
from ringleader.report.output import run_metrics
from ringleader.scenario import load_scenario
from ringleader.scenario.parse import LinkSpecCfg, NetworkCfg
from ringleader.sim import simulate

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper"
ROBOTS = ROOT / "scenarios" / "robots"

IDEAL = NetworkCfg(control_period=0.02, silent_timeout=1.0, seed=1, leader_consensus=0.1,
                   default=LinkSpecCfg(loss=0.0, latency=0.0, jitter=0.0, duplicate=0.0,
                                       reorder=0.0, burst=None), links=(), skew=())
LOSSY = dataclasses.replace(IDEAL, default=dataclasses.replace(IDEAL.default, loss=0.1,
                                                               latency=0.02, jitter=0.005))


def pair_series(traj, lookahead=None):
    """(t, least pair distance) over the samples (of the look-ahead points with ``lookahead``)."""
    ts, ds = [], []
    for t, ids, pos, _v, _s in traj.samples():
        m = ids > 0
        p = pos[m]
        if lookahead is not None:
            rows = np.flatnonzero(traj.t == t)
            th = traj.pose[rows][m, 0]
            p = p + lookahead * np.column_stack([np.cos(th), np.sin(th)])
        d = np.linalg.norm(p[:, None] - p[None, :], axis=-1)
        d[np.diag_indices(len(p))] = np.inf
        ts.append(t)
        ds.append(d.min())
    return np.array(ts), np.array(ds)


def run(scn, network=None):
    if network is not None:
        scn = dataclasses.replace(scn, network=network)
    t0 = time.perf_counter()
    res = simulate(scn)
    wall = time.perf_counter() - t0
    m = run_metrics(res)
    ids, pos, _v, _s = res.traj.at(res.t_end)
    lead = pos[ids == 0][0]
    return res, {"min_pair_distance": m["min_pair_distance"],
                 "min_clearance": m["min_clearance"][0],
                 "final_side_spread": m["final_side_spread"],
                 "leader_final": [float(lead[0]), float(lead[1])],
                 "safety_active_steps": res.stats.get("safety_active_steps"),
                 "safety_infeasible_steps": res.stats.get("safety_infeasible_steps"),
                 "wall_s": wall}


def draw_obstacle(ax, ob):
    from matplotlib.patches import Ellipse, Polygon, Rectangle

    if ob.polygon is not None:
        ax.add_patch(Polygon(ob.polygon, color="0.6"))
        cx, cy, a2, b2, ang = ob.ellipse
        ax.add_patch(Ellipse((cx, cy), 2 / math.sqrt(a2), 2 / math.sqrt(b2),
                             angle=math.degrees(ang), fill=False, ls=":", color="0.3"))
    else:
        (cx, cy), (v1, v2) = ob.center, ob.half_size
        ax.add_patch(Rectangle((cx - v1, cy - v2), 2 * v1, 2 * v2, color="0.6"))
        ax.add_patch(Ellipse((cx, cy), 2 * math.sqrt(2) * v1, 2 * math.sqrt(2) * v2, fill=False,
                             ls=":", color="0.3"))


def paths(ax, res, title, headings=False):
    tr = res.traj
    for rid in sorted(set(tr.ids.tolist())):
        t, p, _s = tr.path(rid)
        ax.plot(p[:, 0], p[:, 1], "k--" if rid == 0 else "-", lw=0.8 if rid == 0 else 1.0,
                label="leader" if rid == 0 else f"robot {rid}")
        if headings and rid > 0:
            m = np.flatnonzero(tr.ids == rid)[::400]
            th = tr.pose[m, 0]
            ax.quiver(tr.pos[m, 0], tr.pos[m, 1], np.cos(th), np.sin(th), scale=40, width=0.003)
    for ob in res.scenario.obstacles:
        draw_obstacle(ax, ob)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (nondimensional)")
    ax.set_ylabel("y (nondimensional)")
    ax.legend(fontsize=6, loc="upper left")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--img", default=str(ROOT / "docs" / "img"))
    ap.add_argument("--json", default=str(ROOT / "docs" / "robots.json"))
    ap.add_argument("--demo-only", action="store_true", help="only the demo's seeds, printed")
    a = ap.parse_args()
    if a.demo_only:
        demo_seeds()
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img = pathlib.Path(a.img)
    img.mkdir(parents=True, exist_ok=True)
    out: dict = {}
    paper = load_scenario(PAPER / "scenario3.toml")
    safe = load_scenario(ROBOTS / "scenario3_safety.toml")
    uni = load_scenario(ROBOTS / "scenario3_unicycle.toml")
    hexa = load_scenario(ROBOTS / "hexagon.toml")

    rows = []
    series = {}
    for label, scn, net in [("paper's law, centralized", paper, None),
                            ("min_separation 0.5, centralized", safe, None),
                            ("paper's law, network mode, no loss", paper, IDEAL),
                            ("min_separation 0.5, network mode, no loss", safe, IDEAL),
                            ("paper's law, network, loss 0.1 + latency 20 ms + jitter 5 ms",
                             paper, LOSSY),
                            ("min_separation 0.5, network, loss 0.1 + latency 20 ms + jitter "
                             "5 ms", safe, LOSSY)]:
        res, m = run(scn, net)
        out[label] = m
        series[label] = pair_series(res.traj)
        rows.append((label, m))
    res_u, m_u = run(uni)
    label_u = "unicycles, min_separation 0.5 + obstacle_margin 0.3, centralized"
    out[label_u] = m_u
    out[label_u]["min_pair_distance_sampled_lookahead"] = float(pair_series(res_u.traj, 0.2)[1].min())
    out[label_u]["min_pair_distance_sampled_axle"] = float(pair_series(res_u.traj)[1].min())
    rows.append((label_u, m_u))
    res_un, m_un = run(uni, IDEAL)
    label_un = "unicycles, min_separation 0.5 + obstacle_margin 0.3, network mode, no loss"
    out[label_un] = m_un
    rows.append((label_un, m_un))
    no_margin = dataclasses.replace(uni, safety=dataclasses.replace(uni.safety,
                                                                    obstacle_margin=0.0))
    res_nm, m_nm = run(no_margin)
    label_nm = "unicycles, min_separation 0.5, no obstacle_margin, centralized"
    out[label_nm] = m_nm
    rows.append((label_nm, m_nm))
    res_h, m_h = run(hexa)
    label_h = "hexagon, min_separation 0.5, centralized"
    out[label_h] = m_h
    inside = sum(bool(_inside(p, hexa.obstacles[0].polygon))
                 for p in res_h.traj.pos[res_h.traj.ids > 0])
    out[label_h]["samples_inside_polygon"] = inside
    rows.append((label_h, m_h))

    print("| run | least pair distance | least clearance | final side spread | leader at "
          "t_end | filter active / infeasible steps | wall s |")
    print("|---|---|---|---|---|---|---|")
    for label, m in rows:
        act = m["safety_active_steps"]
        print(f"| {label} | {m['min_pair_distance']:.4f} | {m['min_clearance']:.3f} | "
              f"{m['final_side_spread']:.3f} | ({m['leader_final'][0]:.1f}, "
              f"{m['leader_final'][1]:.1f}) | "
              + (f"{act} / {m['safety_infeasible_steps']}" if act is not None else "-")
              + f" | {m['wall_s']:.2f} |")

    # least pair distance over time: the filter off and on, side by side
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=True)
    for ax, kind in zip(axes, ("centralized", "network")):
        for label, (t, d) in series.items():
            if kind not in label:
                continue
            ax.plot(t, d, lw=0.9, label=label.replace(", centralized", ""))
        ax.axhline(0.5, color="k", lw=0.6, ls=":")
        ax.set_yscale("log")
        ax.set_xlabel("t (mission s)")
        ax.set_title(f"Scenario 3, {kind}: least distance between two robots", fontsize=9)
        ax.legend(fontsize=6)
    axes[0].set_ylabel("least pair distance")
    fig.tight_layout()
    fig.savefig(img / "robots_safety_pairs.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    paths(axes[0], res_u, "unicycles through Scenario 3 (axle centres, headings every 4 s)",
          headings=True)
    paths(axes[1], res_h, "a team past a hexagon (its least ellipse dotted)")
    fig.tight_layout()
    fig.savefig(img / "robots_unicycle_hexagon.png", dpi=110)
    plt.close(fig)
    out["demo_seeds"] = demo_seeds()
    pathlib.Path(a.json).write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")


def demo_seeds() -> dict:
    """The demo (scenarios/demo.toml: six unicycles with the safety layer, 10 % loss, 20 ms
    latency, a kill and an add) over seeds 1..10 of the network mode, and the same team as point
    masses with the filter: does it form after the last event, how close do two robots come (the
    controlled points, sampled at the control period; not promised under loss)? Prints a table."""
    demo = load_scenario(ROOT / "scenarios" / "demo.toml")
    assert demo.robot.model == "unicycle" and demo.safety.min_separation > 0
    variants = {
        "point masses + min_separation 0.5": dataclasses.replace(
            demo, robot=dataclasses.replace(demo.robot, model="point", lookahead=None,
                                            max_speed=None, max_turn_rate=None),
            safety=dataclasses.replace(demo.safety, obstacle_margin=0.0)),
        "unicycles + min_separation 0.5 + obstacle_margin 0.3 (scenarios/demo.toml)": demo,
    }
    out = {}
    print("\n| demo variant (network mode, seeds 1..10) | formed | final side spread per seed | "
          "least pair distance, min .. max |")
    print("|---|---|---|---|")
    for label, scn in variants.items():
        runs = []
        for seed in range(1, 11):
            sc = dataclasses.replace(scn, network=dataclasses.replace(scn.network, seed=seed))
            m = run_metrics(simulate(sc))
            runs.append({"seed": seed, "formed": m["formed_after_last_event"],
                         "verdict": m["verdict"], "final_side_spread": m["final_side_spread"],
                         "min_pair_distance": m["min_pair_distance"]})
        out[label] = runs
        print(f"| {label} | {sum(bool(r['formed']) for r in runs)} of {len(runs)} | "
              + ", ".join(f"{r['final_side_spread']:.3f}" for r in runs)
              + f" | {min(r['min_pair_distance'] for r in runs):.4f} .. "
              f"{max(r['min_pair_distance'] for r in runs):.4f} |")
    return out


def _inside(p, verts) -> bool:
    v = np.asarray(verts)
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * (p[1] - v[:, 1]) - e[:, 1] * (p[0] - v[:, 0])
    return bool(np.all(cross > 0) or np.all(cross < 0))


if __name__ == "__main__":
    assert _core  # (the compiled core runs every number here)
    main()
