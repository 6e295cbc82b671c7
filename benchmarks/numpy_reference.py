#!/usr/bin/env python3
"""A vectorized NumPy reference of the core's World.step() (speed comparison only).

The same law as ringleader._core.World for N robots in formation mode about a virtual leader, no
obstacles (Rezaee & Abdollahi, IEEE TIE 2014):

  push   (6)  f_rep,k = kr q_k sum_i q_i (p_k - p_i) / r_ki^3,  r^2 -> max(r^2, min_distance^2),
              self term zero (p_k - p_k = 0)
  pull   (9)  f_pull,k = -ks_k (p_k - p_v)(|p_k - p_v|^2 - alpha^2)
  limit       |f| <= max_force (scaled), if max_force > 0
  step   (1)  exact zero-order hold: x += xv v + xf f ; v = ev v + vf f   (dynamics.hpp)
  leader      moved by the same ZOH under a constant force (its program), or fixed

The core never lets two robots be closer than min_distance without a separate id-ordered push
(Stepper::separate_coincident); the reference does not model that and the check asserts it does
not happen. Tuning: all (N, N) work is done in preallocated buffers with in-place ufuncs
(out=...), rows in blocks (block=None: one (N, N) block), no Python loop over robots.

    python3 benchmarks/numpy_reference.py [--quick]     # correctness check against the core
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def zoh_coefficients(mass: float, damping: float, kd: float, h: float):
    """(ev, vf, xv, xf) of ZohStep::set in dynamics.hpp (phi1/phi2 form, z = (B + kd) h / M):
    ev = e^-z, xv = h phi1, vf = h phi1 / M, xf = h^2 phi2 / M, phi1 = (1 - e^-z)/z,
    phi2 = (z - 1 + e^-z)/z^2 (Horner series of 18 terms for z < 1)."""
    z = (damping + kd) / mass * h
    if z < 1.0:
        phi1 = phi2 = 0.0
        for n in range(17, -1, -1):
            phi1 = 1.0 / math.factorial(n + 1) - z * phi1
            phi2 = 1.0 / math.factorial(n + 2) - z * phi2
    else:
        phi1 = -math.expm1(-z) / z
        phi2 = (math.expm1(-z) + z) / (z * z)
    return math.exp(-z), h * phi1 / mass, h * phi1, h * h * phi2 / mass


class NumpyWorld:
    """N robots about a leader; state in float64 arrays x, y, vx, vy (N,), q, ks (N,)."""

    def __init__(self, pos, vel, q, ks, *, mass=1.0, damping=1.0, kd=9.0, alpha=3.0, kr=10.0,
                 max_force=0.0, min_distance=1e-3, dt=1e-3, leader=(0.0, 0.0),
                 leader_vel=(0.0, 0.0), leader_fixed=True, leader_force=(0.0, 0.0),
                 block: int | str | None = "auto", dtype=np.float64):
        self.dtype = dt_ = np.dtype(dtype)
        pos = np.asarray(pos, dt_)
        vel = np.asarray(vel, dt_)
        n = pos.shape[0]
        self.n = n
        self.x = np.ascontiguousarray(pos[:, 0])
        self.y = np.ascontiguousarray(pos[:, 1])
        self.vx = np.ascontiguousarray(vel[:, 0])
        self.vy = np.ascontiguousarray(vel[:, 1])
        self.q = np.broadcast_to(np.asarray(q, dt_), (n,)).copy()
        self.ks = np.broadcast_to(np.asarray(ks, dt_), (n,)).copy()
        self.alpha2 = dt_.type(alpha * alpha)
        self.kr = dt_.type(kr)
        self.max_force = float(max_force)
        self.md2 = dt_.type(min_distance * min_distance)
        self.ev, self.vf, self.xv, self.xf = (dt_.type(c) for c in zoh_coefficients(mass, damping, kd, dt))
        self.lp = np.array(leader, dt_)
        self.lv = np.array(leader_vel, dt_)
        self.leader_fixed = bool(leader_fixed)
        self.lf = np.array(leader_force, dt_)
        self.steps = 0
        self.dt = dt
        if block == "auto":  # rows per block: the four (b, N) buffers stay about 1 MB (L2)
            block = max(8, 32768 // max(n, 1))
        b = n if (block is None or block >= n) else int(block)
        self.block = b
        # (b, N) work buffers, allocated once.
        self._dx = np.empty((b, n), dt_)
        self._dy = np.empty((b, n), dt_)
        self._r2 = np.empty((b, n), dt_)
        self._t = np.empty((b, n), dt_)
        # (N,) buffers.
        self.fx = np.empty(n, dt_)
        self.fy = np.empty(n, dt_)
        self._ex = np.empty(n, dt_)
        self._ey = np.empty(n, dt_)
        self._d2 = np.empty(n, dt_)
        self._s = np.empty(n, dt_)
        self.min_r2 = np.inf

    # --- eq. (6): the all-pairs push, into fx, fy ---
    def sum_repulsion(self) -> None:
        n, b = self.n, self.block
        x, y, q = self.x, self.y, self.q
        qrow = q[None, :]
        for k0 in range(0, n, b):
            k1 = min(n, k0 + b)
            m = k1 - k0
            dx, dy, r2, t = self._dx[:m], self._dy[:m], self._r2[:m], self._t[:m]
            np.subtract(x[k0:k1, None], x[None, :], out=dx)      # x_k - x_i
            np.subtract(y[k0:k1, None], y[None, :], out=dy)
            np.multiply(dx, dx, out=r2)
            np.multiply(dy, dy, out=t)
            np.add(r2, t, out=r2)
            np.maximum(r2, self.md2, out=r2)                      # softening; self term: dx = 0
            np.sqrt(r2, out=t)
            np.multiply(t, r2, out=t)                             # r^3
            np.divide(qrow, t, out=t)                             # q_i / r^3
            np.einsum("ij,ij->i", dx, t, out=self.fx[k0:k1])
            np.einsum("ij,ij->i", dy, t, out=self.fy[k0:k1])
        np.multiply(self.fx, q, out=self.fx)
        np.multiply(self.fx, self.kr, out=self.fx)
        np.multiply(self.fy, q, out=self.fy)
        np.multiply(self.fy, self.kr, out=self.fy)

    def min_pair_distance2(self) -> float:
        """Least squared pair distance now (for the check; not part of step())."""
        d2 = (self.x[:, None] - self.x[None, :]) ** 2 + (self.y[:, None] - self.y[None, :]) ** 2
        np.fill_diagonal(d2, np.inf)
        return float(d2.min()) if self.n > 1 else math.inf

    # --- one step: forces from the state at t, then ZOH for every body ---
    def step(self, n_steps: int = 1) -> None:
        ex, ey, d2, s = self._ex, self._ey, self._d2, self._s
        fx, fy = self.fx, self.fy
        for _ in range(n_steps):
            self.sum_repulsion()
            # eq. (9): f += -ks (p - p_v)(|p - p_v|^2 - alpha^2)
            np.subtract(self.x, self.lp[0], out=ex)
            np.subtract(self.y, self.lp[1], out=ey)
            np.multiply(ex, ex, out=d2)
            np.multiply(ey, ey, out=s)
            np.add(d2, s, out=d2)
            np.subtract(d2, self.alpha2, out=d2)
            np.multiply(d2, self.ks, out=d2)                      # ks (d2 - alpha^2)
            np.multiply(ex, d2, out=ex)
            np.multiply(ey, d2, out=ey)
            np.subtract(fx, ex, out=fx)
            np.subtract(fy, ey, out=fy)
            if self.max_force > 0:                                # scale |f| down to max_force
                np.multiply(fx, fx, out=d2)
                np.multiply(fy, fy, out=s)
                np.add(d2, s, out=d2)
                np.sqrt(d2, out=d2)
                np.divide(self.max_force, d2, out=s, where=d2 > self.max_force)
                np.copyto(s, 1.0, where=~(d2 > self.max_force))
                np.multiply(fx, s, out=fx)
                np.multiply(fy, s, out=fy)
            # ZOH: x += xv v + xf f ; v = ev v + vf f
            for p, v, f in ((self.x, self.vx, fx), (self.y, self.vy, fy)):
                np.multiply(v, self.xv, out=ex)
                np.multiply(f, self.xf, out=ey)
                np.add(ex, ey, out=ex)
                np.add(p, ex, out=p)
                np.multiply(v, self.ev, out=v)
                np.multiply(f, self.vf, out=ey)
                np.add(v, ey, out=v)
            if not self.leader_fixed:
                self.lp += self.xv * self.lv + self.xf * self.lf
                self.lv[:] = self.ev * self.lv + self.vf * self.lf
            self.steps += 1

    def positions(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])


# --- a common initial state for the core and the reference ---

def initial_state(n: int, seed: int = 1, spacing: float = 0.5):
    """A smooth (non-chaotic, non-stiff at dt = 1e-3) test world of n robots about a leader at
    the origin: a jittered ring of radius R = max(3, n spacing / 2 pi), alpha = R, charges
    q ~ U(0.5, 1.5), gains ks ~ U(50, 150) (3 / R)^2 (the paper's stiffness 2 ks alpha^2 at any R),
    small random velocities. Returns (pos, vel, q, ks, alpha).

    (A cramped start with the paper's q = 10 is chaotic or, for large n, stiff: the core and the
    reference then part at the rounding level and diverge, which says nothing about the law.)"""
    rng = np.random.default_rng(seed)
    radius = max(3.0, n * spacing / (2 * np.pi))
    step = 2 * np.pi * radius / max(n, 1)
    th = 2 * np.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / max(n, 1)
    r = radius + rng.uniform(-0.2, 0.2, n) * min(step, 1.0)
    pos = np.column_stack([r * np.cos(th), r * np.sin(th)])
    vel = rng.normal(0.0, 0.1, size=(n, 2))
    q = rng.uniform(0.5, 1.5, n)
    ks = rng.uniform(50.0, 150.0, n) * (3.0 / radius) ** 2
    return pos, vel, q, ks, radius


def core_world(pos, vel, q, ks, *, single=False, leader=(0.0, 0.0), leader_vel=(0.0, 0.0),
               leader_fixed=True, leader_force=(0.0, 0.0), **kw):
    """The same world in the core (World, or WorldF32 with single=True)."""
    from ringleader import _core

    cls = _core.WorldF32 if single else _core.World
    prog = [[(0, float(leader_force[0]))], [(0, float(leader_force[1]))]]  # CONST programs
    w = cls(has_leader=True, leader_fixed=leader_fixed, leader_force=prog, **kw)
    w.set_leader(leader, leader_vel)
    qa = np.broadcast_to(np.asarray(q, float), (len(pos),))
    ka = np.broadcast_to(np.asarray(ks, float), (len(pos),))
    for i, (p, v) in enumerate(zip(pos, vel)):
        w.add_robot(i + 1, p, v, float(qa[i]), float(ka[i]))
    w.reset_stats()
    return w


def check(n: int = 50, steps: int = 500, *, max_force: float = 0.0, leader_fixed: bool = True,
          leader_force=(0.0, 0.0), block="auto", seed: int = 1, tol: float = 1e-9) -> dict:
    """Same initial state through the core World and the reference for `steps` steps."""
    pos, vel, q, ks, alpha = initial_state(n, seed)
    kw = dict(mass=1.0, damping=1.0, kd=9.0, alpha=alpha, kr=10.0, max_force=max_force,
              min_distance=1e-3, dt=1e-3)
    lv = (0.3, -0.2)
    w = core_world(pos, vel, q, ks, leader=(0.05, -0.025), leader_vel=lv, leader_fixed=leader_fixed,
                   leader_force=leader_force, **kw)
    ref = NumpyWorld(pos, vel, q, ks, leader=(0.05, -0.025), leader_vel=lv,
                     leader_fixed=leader_fixed, leader_force=leader_force, block=block, **kw)
    w.step(steps)
    ref.step(steps)
    pc = w.positions()
    pr = ref.positions()
    scale = float(np.max(np.abs(pr)))
    err = float(np.max(np.abs(pc - pr))) / scale
    snap = w.snapshot()
    lead_err = float(np.max(np.abs(snap[0, :2] - ref.lp))) / max(1.0, float(np.max(np.abs(ref.lp))))
    moved = float(np.max(np.abs(pr - pos))) / scale
    md = math.sqrt(ref.min_pair_distance2())
    ok = err <= tol and lead_err <= tol and md > kw["min_distance"]
    return {"n": n, "steps": steps, "max_force": max_force, "leader_fixed": leader_fixed,
            "leader_force": list(leader_force), "block": block, "max_rel_pos_err": err,
            "leader_rel_err": lead_err, "rel_motion": moved, "min_pair_distance": md, "tol": tol,
            "ok": bool(ok)}


def main() -> int:
    from _common import save, table, use_repo_python

    use_repo_python()
    ap = argparse.ArgumentParser(description="check the NumPy reference against the core")
    ap.add_argument("--quick", action="store_true", help="fewer robots and steps (CI smoke)")
    args = ap.parse_args()
    steps = 200 if args.quick else 2000
    cases = [
        dict(n=40, leader_fixed=True),
        dict(n=40, leader_fixed=False, leader_force=(0.0, 0.0)),
        dict(n=40, leader_fixed=False, leader_force=(8.0, 8.0), max_force=20.0),
        dict(n=300, leader_fixed=True, block=64),
        dict(n=300, leader_fixed=False, leader_force=(3.0, -1.0), block=None, max_force=50.0),
    ]
    if args.quick:
        cases = cases[:3] + [dict(n=120, leader_fixed=True, block=64)]
    res = [check(steps=steps, **c) for c in cases]
    rows = [[r["n"], r["steps"], "fixed" if r["leader_fixed"] else f"f={r['leader_force']}",
             r["max_force"] or "-", r["block"], f"{r['rel_motion']:.2g}",
             f"{r['max_rel_pos_err']:.2e}", f"{r['leader_rel_err']:.1e}",
             "ok" if r["ok"] else "FAIL"] for r in res]
    print("core World (double) vs NumPy reference, same initial state, positions after the steps")
    print(table(["N", "steps", "leader", "max|f|", "block", "moved", "rel err", "leader err", ""],
                rows))
    print("saved", save("quick/numpy_reference" if args.quick else "numpy_reference",
                        {"checks": res}))
    return 0 if all(r["ok"] for r in res) else 1


if __name__ == "__main__":
    sys.exit(main())
