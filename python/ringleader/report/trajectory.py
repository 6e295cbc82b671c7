"""The trajectory of a runtime that records state messages (``simulate``'s network mode and
``ringleader swarm``): rows from the messages seen, built in arrays
(:func:`trajectory_from_messages`) and, as its reference, in a loop (:func:`build_trajectory`);
and the statistics such a run is measured with at sample resolution (:func:`sampled_stats`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..results import Trajectory
from .geometry import min_clearances

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["build_trajectory", "pose_rows", "sampled_stats", "trajectory_from_messages",
           "unicycle_rows"]


def build_trajectory(scn: Scenario, net, records: dict, presence_log: list):
    """The reference of :func:`trajectory_from_messages` (which simulate and swarm use: the
    same numbers in arrays; tests hold them equal), written as a loop. Rows from the messages
    seen: at each sample time (every max(run.sample, control_period)),
    every robot whose token was up and whose latest message is at most one silent_timeout old and
    not 'leaving'; id 0 = the mean of the active robots' leader copies (each carried along its
    velocity from its message's stamp to the sample time). records[id] = rows
    (t_true, x, y, vx, vy, status, lx, ly, lvx, lvy, incarnation, seq, wall). Also returns the
    leader copies' spread (greatest distance of a copy from their mean) per sample."""
    ts = max(scn.run.sample, net.control_period)
    n = int(math.floor(scn.run.t_end / ts + 1e-9))
    times = np.round(np.arange(n + 1) * ts, 12)
    alive_at: dict[int, list] = {}
    for t, rid, alive in presence_log:
        alive_at.setdefault(rid, []).append((t, alive))
    per: dict[int, np.ndarray] = {}
    for rid, rows in records.items():
        if rows:
            a = np.array(rows, dtype=np.float64)
            per[rid] = a[np.argsort(a[:, 0], kind="stable")]
    out_t, out_id, out_p, out_v, out_s = [], [], [], [], []
    spread = []
    has_leader = scn.leader is not None
    for t in times:
        rows, leads = [], []
        for rid in sorted(per):
            a = per[rid]
            k = int(np.searchsorted(a[:, 0], t + 1e-9, side="right")) - 1
            if k < 0 or t - a[k, 0] > net.silent_timeout or not _alive(alive_at, rid, t):
                continue
            r = a[k]
            if int(r[5]) == 2:  # leaving
                continue
            rows.append((rid, r))
            if int(r[5]) == 0:  # its leader copy, carried to t along its velocity
                dt = t - r[0]
                leads.append((r[6] + r[8] * dt, r[7] + r[9] * dt, r[8], r[9]))
        if has_leader and leads:
            L = np.array(leads)
            c = L.mean(axis=0)
            spread.append((float(t), float(np.max(np.linalg.norm(L[:, :2] - c[:2], axis=1)))))
            out_t.append(t); out_id.append(0); out_p.append(c[:2]); out_v.append(c[2:4]); out_s.append(0)
        for rid, r in rows:
            out_t.append(t); out_id.append(rid); out_p.append(r[1:3]); out_v.append(r[3:5])
            out_s.append(1 if int(r[5]) == 1 else 0)  # joining counts as active
    traj = Trajectory(t=np.array(out_t, dtype=np.float64), ids=np.array(out_id, dtype=np.int64),
                      pos=np.array(out_p, dtype=np.float64).reshape(-1, 2),
                      vel=np.array(out_v, dtype=np.float64).reshape(-1, 2),
                      status=np.array(out_s, dtype=np.int8))
    return traj, spread


def _alive(iv: dict, rid: int, t: float) -> bool:
    ev = iv.get(rid)
    if not ev or ev[0][0] > t:
        return True  # no token change known before t: trust the messages
    state = True
    for te, alive in ev:
        if te > t:
            break
        state = alive
    return state


def sampled_stats(traj: Trajectory, scn: Scenario) -> dict:
    """min_pair_distance and min_clearance over the samples (the runtimes are measured at
    sample resolution, not at every physics step); a clearance is the distance to the obstacle
    itself, the polygon for a polygon obstacle (geometry.min_clearances)."""
    best = math.inf
    for _t, ids, pos, _v, _s in traj.samples():
        p = pos[ids > 0]
        if len(p) >= 2:
            d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
            d[np.diag_indices(len(p))] = math.inf
            best = min(best, float(d.min()))
    clear = min_clearances(traj.pos[traj.ids > 0], scn.obstacles)
    return {"min_pair_distance": best, "min_clearance": clear, "inside_ellipse_steps": 0,
            "nonfinite_steps": 0}


def trajectory_from_messages(records: dict, presence_log: Sequence, *, sample: float,
                             t_end: float, silent_timeout: float, has_leader: bool
                             ) -> tuple[Trajectory, list]:
    """The Trajectory that :func:`build_trajectory` builds from the state messages seen, the
    same numbers (a test holds them equal), in arrays: memory of the order of the trajectory
    itself instead of Python objects per row, and whole-column NumPy instead of a Python loop
    per robot and sample.

    ``records[id]``: rows (t_true, x, y, vx, vy, status, lx, ly, lvx, lvy, incarnation, seq,
    wall); ``presence_log``: (t, id, alive) in time order. At each sample time t_k =
    round(k * sample, 12), k = 0..floor(t_end / sample + 1e-9): each robot whose latest row
    stamped at or before t_k + 1e-9 is at most ``silent_timeout`` old, whose token was up
    (no change known before t_k counts as up) and which is not leaving (status 2); id 0 (if
    ``has_leader`` and some such robot is active, status 0) = the mean of the active robots'
    leader copies, each carried to t_k along its velocity. Status written: 1 frozen, else 0
    (joining counts as active). Also returns [(t_k, spread)]: the largest distance of a copy
    from that mean."""
    n = int(math.floor(t_end / sample + 1e-9))
    times = np.round(np.arange(n + 1) * sample, 12)
    tq = times + 1e-9
    rids = sorted(rid for rid, rows in records.items() if len(rows))
    m = len(rids)
    cols = m + 1  # column 0: the leader
    present = np.zeros((n + 1, cols), dtype=bool)
    pos = np.zeros((n + 1, cols, 2))
    vel = np.zeros((n + 1, cols, 2))
    status = np.zeros((n + 1, cols), dtype=np.int8)
    lsum = np.zeros((n + 1, 4))  # the leads' sums, added in id order (as np.mean adds rows)
    lcount = np.zeros(n + 1, dtype=np.int64)
    events: dict = {}
    for t, rid, alive in presence_log:
        events.setdefault(rid, []).append((t, alive))

    def latest(rid):
        """Per sample: used (bool), status, the row used; and the active robots' lead."""
        a = np.asarray(records[rid], dtype=np.float64)
        a = a[np.argsort(a[:, 0], kind="stable")]
        k = np.searchsorted(a[:, 0], tq, side="right") - 1
        ok = k >= 0
        r = a[np.where(ok, k, 0)]
        ok &= ~(times - r[:, 0] > silent_timeout)
        ev = events.get(rid)
        if ev:  # the state of the last change before the first one after t (netsim's rule)
            te = np.maximum.accumulate(np.array([e[0] for e in ev], dtype=np.float64))
            up = np.array([bool(e[1]) for e in ev])
            first_after = np.searchsorted(te, times, side="right")
            ok &= np.where(first_after == 0, True, up[np.maximum(first_after - 1, 0)])
        st = r[:, 5].astype(np.int64)
        ok &= st != 2
        act = ok & (st == 0)
        lead = np.zeros((n + 1, 4))  # computed where used only (elsewhere it may be anything)
        ra = r[act]
        dt = times[act] - ra[:, 0]
        lead[act] = np.column_stack([ra[:, 6] + ra[:, 8] * dt, ra[:, 7] + ra[:, 9] * dt,
                                     ra[:, 8], ra[:, 9]])
        return ok, act, r, lead

    for j, rid in enumerate(rids, start=1):
        ok, act, r, lead = latest(rid)
        present[:, j] = ok
        pos[:, j] = r[:, 1:3]
        vel[:, j] = r[:, 3:5]
        status[:, j] = r[:, 5].astype(np.int64) == 1
        first = act & (lcount == 0)
        more = act & (lcount > 0)
        lsum[first] = lead[first]
        lsum[more] += lead[more]
        lcount += act
    spread = []
    if has_leader:
        have = lcount > 0
        c = np.zeros((n + 1, 4))
        c[have] = lsum[have] / lcount[have, None]
        far = np.full(n + 1, -np.inf)
        for rid in rids:  # again, rather than hold every robot's leads at once
            _ok, act, _r, lead = latest(rid)
            dx, dy = lead[act, 0] - c[act, 0], lead[act, 1] - c[act, 1]
            far[act] = np.maximum(far[act], np.sqrt(dx * dx + dy * dy))
        present[:, 0] = have
        pos[:, 0] = c[:, :2]
        vel[:, 0] = c[:, 2:4]
        spread = [(float(t), float(f)) for t, f in zip(times[have], far[have])]
    ids = np.broadcast_to(np.array([0] + rids, dtype=np.int64), present.shape)
    tt = np.broadcast_to(times[:, None], present.shape)
    traj = Trajectory(t=tt[present], ids=ids[present], pos=pos[present], vel=vel[present],
                      status=status[present])
    return traj, spread


def unicycle_rows(rows) -> tuple[np.ndarray, np.ndarray]:
    """A unicycle's rows from its state messages v2 (docs/protocol.md), as the network mode
    records them from the robot itself (a test holds the two equal).

    ``rows``: (n, >= 15) float64, the 13 columns of :func:`trajectory_from_messages`' records
    as the message says them (x, y, vx, vy of the look-ahead point), then theta (rad) and
    lookahead (> 0). Returns (axle rows (n, 13): x, y the axle centre, (x, y) - l (cos, sin)
    theta (U2), vx, vy = v (cos, sin) theta, the other columns unchanged; poses (n, 4): t,
    theta, v, omega, with (v, omega) = (c vx + s vy, (-s vx + c vy) / l) (U4), docs/design.md)."""
    a = np.asarray(rows, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] < 15:
        raise ValueError(f"unicycle_rows: expected (n, >= 15) rows, got shape {a.shape}")
    th, la = a[:, 13], a[:, 14]
    c, s = np.cos(th), np.sin(th)
    vx, vy = a[:, 3], a[:, 4]
    v = c * vx + s * vy
    om = (c * vy - s * vx) / la
    axle = a[:, :13].copy()
    axle[:, 1] = a[:, 1] - la * c
    axle[:, 2] = a[:, 2] - la * s
    axle[:, 3] = v * c
    axle[:, 4] = v * s
    return axle, np.column_stack((a[:, 0], th, v, om))


def pose_rows(traj: Trajectory, poses: dict) -> np.ndarray:
    """(rows, 3) theta, v, omega of each trajectory row (``Trajectory.pose``): the pose of the
    robot's row it shows (its latest at or before the sample time, as trajectory_from_messages
    picks: ``poses[id]`` rows (t, theta, v, omega) in the time order of that robot's records,
    ties in arrival order); the leader's zeros."""
    out = np.zeros((len(traj), 3))
    for rid, rows in poses.items():
        a = np.asarray(rows, dtype=np.float64)
        m = np.flatnonzero(traj.ids == rid)
        if not m.size or not a.size:
            continue
        k = np.searchsorted(a[:, 0], traj.t[m] + 1e-9, side="right") - 1
        ok = k >= 0
        out[m[ok]] = a[k[ok], 1:4]
    return out


# --------------------------------------------------------------------------------------------
# Fixed-size statistics
# --------------------------------------------------------------------------------------------
