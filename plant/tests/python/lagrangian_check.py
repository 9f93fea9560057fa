#!/usr/bin/env python3
"""Independent check of the crane's equations of motion.

Derives the 6-DOF mass matrix M(q) and the generalised forces f(q, q') of the crane model
symbolically from its Lagrangian (kinetic energy from the positions of the bodies, potential
energy of the drive elasticities and the pendulum, Rayleigh dissipation, resistances and
disturbances through virtual work) and compares them with the values the Rust model computed
at random states (JSON written by plant/tests/lagrangian.rs):

    M(q)·q'' = f(q, q') + Q_drive

Usage: lagrangian_check.py STATES.json   (exit 0: all agree to the tolerance in the file)
"""
import json
import sys

import sympy as sp


def derive():
    t = sp.Symbol("t")
    names = ["alpha", "phi", "psi", "x", "z", "beta"]
    fq = [sp.Function(n)(t) for n in names]
    al, ph, ps, x, z, be = fq
    p = sp.symbols("I1 I2 I3 m m3 C1 b1 C3 b3 r H g M2 ws W vs Mw Fr Ft", real=True)
    I1, I2, I3, m, m3, C1, b1, C3, b3, r, H, g, M2, ws, W, vs, Mw, Fr, Ft = p

    def vel(pos):
        return [sp.diff(c, t) for c in pos]

    # Bodies in the horizontal plane: trolley at radius z on the jib (angle phi), load at
    # radius x, angle psi. Drive inertias rotate with alpha and beta, the slewing part with phi.
    trolley = [z * sp.cos(ph), z * sp.sin(ph)]
    load = [x * sp.cos(ps), x * sp.sin(ps)]
    sq = lambda v: sum(c**2 for c in v)
    T = (
        I1 * sp.diff(al, t) ** 2 / 2
        + I2 * sp.diff(ph, t) ** 2 / 2
        + I3 * sp.diff(be, t) ** 2 / 2
        + m3 * sq(vel(trolley)) / 2
        + m * sq(vel(load)) / 2
    )
    # Pendulum of length H, small angle: m·g·H·(1 − cos θ) ≈ m·g·d²/(2H), d the horizontal
    # distance between trolley and load.
    d2 = sq([a - b for a, b in zip(trolley, load)])
    V = C1 * (al - ph) ** 2 / 2 + C3 * (r * be - z) ** 2 / 2 + m * g * d2 / (2 * H)
    D = b1 * (sp.diff(al, t) - sp.diff(ph, t)) ** 2 / 2 + b3 * (r * sp.diff(be, t) - sp.diff(z, t)) ** 2 / 2
    # Non-conservative forces by virtual work: resistances opposing phi' and z' (regularised
    # Coulomb, tanh), wind torque on the slewing part, wind force on the load (radial Fr,
    # tangential Ft).
    e_r = [sp.cos(ps), sp.sin(ps)]
    e_t = [-sp.sin(ps), sp.cos(ps)]
    F_load = [Fr * a + Ft * b for a, b in zip(e_r, e_t)]
    L = T - V
    qd = [sp.diff(c, t) for c in fq]
    Q = []
    for j, qj in enumerate(fq):
        work = sum(F * sp.diff(c, qj) for F, c in zip(F_load, load))
        if qj is ph:
            work += Mw - M2 * sp.tanh(qd[j] / ws)
        if qj is z:
            work += -W * sp.tanh(qd[j] / vs)
        Q.append(work)
    E = [
        sp.diff(sp.diff(L, qd[j]), t) - sp.diff(L, fq[j]) + sp.diff(D, qd[j]) - Q[j]
        for j in range(6)
    ]
    # Plain symbols for evaluation.
    qs = sp.symbols("q0:6", real=True)
    vs_ = sp.symbols("v0:6", real=True)
    as_ = sp.symbols("a0:6", real=True)
    rep = {}
    for j in range(6):
        rep[sp.diff(fq[j], t, 2)] = as_[j]
    for j in range(6):
        rep[sp.diff(fq[j], t)] = vs_[j]
    for j in range(6):
        rep[fq[j]] = qs[j]
    E = [sp.expand(e.subs(rep)) for e in E]
    M = sp.Matrix(6, 6, lambda i, k: sp.simplify(sp.diff(E[i], as_[k])))
    f = [sp.expand(-e.subs({a: 0 for a in as_})) for e in E]
    return p, qs, vs_, M, f


def main(path):
    data = json.load(open(path))
    tol = data["tolerance"]
    p, qs, vs, M, f = derive()
    off = [(i, k) for i in range(6) for k in range(6) if i != k and M[i, k] != 0]
    if off:
        print(f"mass matrix not diagonal symbolically at {off}: the Rust model assumes it is")
        return 1
    args = list(p) + list(qs) + list(vs)
    mass = sp.lambdify(args, [M[i, i] for i in range(6)], "math")
    force = sp.lambdify(args, f, "math")
    # Scale of each force row: the sum of the magnitudes of its terms (cancellation-safe).
    terms = [sp.Add.make_args(fi) for fi in f]
    scale = sp.lambdify(args, [sum(sp.Abs(a) for a in ts) for ts in terms], "math")
    par = data["params"]
    names = ["I1", "I2", "I3", "m", "m3", "C1", "b1", "C3", "b3", "r", "H", "g", "M2", "ws", "W", "vs"]
    worst = (0.0, None)
    for n, s in enumerate(data["states"]):
        vals = [par[k] for k in names] + [s["wind_torque"], s["wind_radial"], s["wind_tangential"]]
        vals += s["q"] + s["v"]
        mm, ff, sc = mass(*vals), force(*vals), scale(*vals)
        for j in range(6):
            em = abs(s["mass"][j] - mm[j]) / abs(mm[j])
            ef = abs(s["force"][j] - ff[j]) / (sc[j] + 1e-300)
            for what, e in (("mass", em), ("force", ef)):
                if e > worst[0]:
                    worst = (e, f"{what}[{j}] at state {n}")
                if e > tol:
                    print(f"state {n}: {what}[{j}] Rust {s[what][j]!r} vs Lagrangian "
                          f"{(mm if what == 'mass' else ff)[j]!r} (relative {e:.3e} > {tol})")
                    return 1
    print(f"{len(data['states'])} states: mass matrix and generalised forces agree with the "
          f"Lagrangian, worst relative difference {worst[0]:.2e} ({worst[1]})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
