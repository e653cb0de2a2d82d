#!/usr/bin/env python3
"""Fit the MarkerCamera defaults (include/cotrack/model/marker_camera.hpp) to
thesis table 6.2 (static tests a-d, figure 6.10). Pure Python 3, no packages.

Run:  python3 scripts/fit_marker_camera.py
It prints the fitted parameters and the model's table 6.2 figures; the
defaults in the header are these values rounded to 4 significant digits, and
tests/marker_camera_test.cpp recomputes the figures from the C++ model.
      python3 scripts/fit_marker_camera.py --law random-walk
fits instead to the random-walk Kalman-Bucy steady state P = sqrt(q) L^-1/2
(cotrack's filters), where A/C = 17.2 cannot be met at rho = 1000 with c_l >= 0:
it fixes k = 1e4 (variances ~ d^2, the pinhole law) and c_l = 0 and fits rho
to A/C (an alternative for the lead, not the default).

Model (docs/marker_camera.md): for a camera at c with unit optical axis a
looking at a target t on a tag with unit normal n (world frame),
  d = |t - c|, r = (t - c)/d, u_a = 1 - a.r (off-centre), u_o = 1 - (-a.n)
  (tilt of the image plane against the tag), s(d) = (1 + k d^2/d_ref^2)/(1 + k),
  lateral variance  l = s f_xy (1 + c_l u_a^m)(1 + o_l u_o^m)
  depth variance    D = s f_z  (1 + c_d u_a^m)(1 + o_d u_o^m)   (along r)
  R = l I + (D - l) r r^T,  R^-1 = I/l + (1/D - 1/l) r r^T.
Static fused covariance (what the thesis's static test averages, written as
an information sum): P = (P0^-1 + sum_i R_i^-1)^-1, P0 = 1 m^2 I.

Fixed before fitting (priors, not fitted): rho = f_z/f_xy = 1000 (issue 21),
c_d = 0, m = 2, d_ref = 1 m. Fitted (5 unknowns, 5 table figures):
  f_xy      <- mean tr R of a (2.80e-3)
  k, c_l    <- mean tr R of b (5.62e-3) and tr P ratio A/C (1.32e-3 / 7.67e-5)
  o_l, o_d  <- mean tr R of d (1.55e-2) and tr P ratio D/C (2.43e-3 / 7.67e-5)
"""
import math

# Thesis table 6.2, static tests (columns A-D), and the rho.
TR_R_A, TR_R_B, TR_R_D = 2.80e-3, 5.62e-3, 1.55e-2
TR_P_A, TR_P_C, TR_P_D = 1.32e-3, 7.67e-5, 2.43e-3
RHO, C_D, M, D_REF, P0 = 1000.0, 0.0, 2, 1.0, 1.0
K_PINHOLE = 1e4  # the random-walk alternative's fixed variance_growth


def dot(x, y):
    return sum(a * b for a, b in zip(x, y))


def unit(x):
    n = math.sqrt(dot(x, x))
    return [v / n for v in x]


def inv3(m):
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return [[(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
            [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
            [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det]]


def variances(p, cam, target=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)):
    """Lateral and depth variance and the ray for a camera (centre, axis)."""
    centre, axis = cam
    delta = [t - c for t, c in zip(target, centre)]
    d2 = dot(delta, delta)
    r = unit(delta)
    u_a = 1 - dot(axis, r)
    u_o = 1 + dot(axis, normal)
    s = (1 + p["k"] * d2 / D_REF ** 2) / (1 + p["k"])
    lat = s * p["f_xy"] * (1 + p.get("c_l", 0.0) * u_a ** M) * (1 + p["o_l"] * u_o ** M)
    dep = s * p["f_xy"] * p["rho"] * (1 + C_D * u_a ** M) * (1 + p["o_d"] * u_o ** M)
    return lat, dep, r


def tr_R(p, cam):
    lat, dep, _ = variances(p, cam)
    return 2 * lat + dep


def sym_eigenvalues(a):
    """Eigenvalues of a symmetric 3x3 matrix by cyclic Jacobi rotations."""
    a = [row[:] for row in a]
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(3) for j in range(3) if i != j)
        if off < 1e-30 * sum(a[i][i] ** 2 for i in range(3)):
            break
        for i, j in ((0, 1), (0, 2), (1, 2)):
            if a[i][j] == 0:
                continue
            theta = (a[j][j] - a[i][i]) / (2 * a[i][j])
            t = (1 if theta >= 0 else -1) / (abs(theta) + math.sqrt(theta * theta + 1))
            c = 1 / math.sqrt(t * t + 1)
            s = t * c
            for k in range(3):  # columns i, j
                aki, akj = a[k][i], a[k][j]
                a[k][i], a[k][j] = c * aki - s * akj, s * aki + c * akj
            for k in range(3):  # rows i, j
                aik, ajk = a[i][k], a[j][k]
                a[i][k], a[j][k] = c * aik - s * ajk, s * aik + c * ajk
    return [a[0][0], a[1][1], a[2][2]]


LAW = "information"  # or "random-walk": tr P = tr L^-1/2 (sqrt(q) omitted)


def tr_P(p, cams):
    info = [[(1 / P0 if i == j else 0.0) for j in range(3)] for i in range(3)]
    for cam in cams:
        lat, dep, r = variances(p, cam)
        for i in range(3):
            for j in range(3):
                info[i][j] += (1 / lat if i == j else 0.0) + (1 / dep - 1 / lat) * r[i] * r[j]
    if LAW == "random-walk":
        return sum(1 / math.sqrt(lam) for lam in sym_eigenvalues(info))
    P = inv3(info)
    return P[0][0] + P[1][1] + P[2][2]


DOWN = [0.0, 0.0, -1.0]
SETUP = {
    "a": [([0.0, 0.0, 1.0], DOWN)],
    "b": [([1.0, 0.0, 1.0], DOWN)],
    "c": [([1.0, 0.0, 1.0], DOWN), ([-1.0, 0.0, 1.0], DOWN)],
    "d": [([1.0, 0.0, 1.0], unit([-1.0, 0.0, -1.0])), ([-1.0, 0.0, 1.0], unit([1.0, 0.0, -1.0]))],
}


def newton2(residual, x, names, p):
    """Solves residual(p) = 0 for the two entries `names` of p, in log space."""
    for _ in range(100):
        for n, v in zip(names, x):
            p[n] = math.exp(v)
        f = residual(p)
        if max(abs(v) for v in f) < 1e-13:
            return p
        J = [[0.0, 0.0], [0.0, 0.0]]
        for j in range(2):
            h = 1e-6
            q = dict(p)
            q[names[j]] = math.exp(x[j] + h)
            fj = residual(q)
            for i in range(2):
                J[i][j] = (fj[i] - f[i]) / h
        det = J[0][0] * J[1][1] - J[0][1] * J[1][0]
        dx = [(J[1][1] * f[0] - J[0][1] * f[1]) / det, (J[0][0] * f[1] - J[1][0] * f[0]) / det]
        step = min(1.0, 1.0 / max(abs(dx[0]), abs(dx[1])))
        x = [x[0] - step * dx[0], x[1] - step * dx[1]]
    raise RuntimeError("fit did not converge")


def fit():
    p = {"f_xy": TR_R_A / (2 + RHO), "rho": RHO, "k": 1.0, "c_l": 1.0, "o_l": 1.0, "o_d": 1.0}

    def ab(q):  # log residuals of tr R_b and A/C; f_xy follows tr R_a = f_xy (2 + rho)
        q["f_xy"] = TR_R_A / (2 + q["rho"])
        return [math.log(tr_R(q, SETUP["b"][0]) / TR_R_B),
                math.log(tr_P(q, SETUP["a"]) / tr_P(q, SETUP["c"]) / (TR_P_A / TR_P_C))]

    if LAW == "random-walk":
        # tr R_b is then 2 tr R_a = 5.60e-3 whatever c_l (depth dominates), so
        # c_l = 0 and A/C alone sets rho (bisection in log rho).
        p["k"], p["c_l"] = K_PINHOLE, 0.0
        lo, hi = math.log(10.0), math.log(1e6)
        for _ in range(200):
            p["rho"] = math.exp(0.5 * (lo + hi))
            if ab(p)[1] < 0:
                lo = math.log(p["rho"])
            else:
                hi = math.log(p["rho"])
    else:
        newton2(ab, [0.0, 0.0], ["k", "c_l"], p)
    p["f_xy"] = TR_R_A / (2 + p["rho"])
    newton2(lambda q: [math.log(tr_R(q, SETUP["d"][0]) / TR_R_D),
                       math.log(tr_P(q, SETUP["d"]) / tr_P(q, SETUP["c"]) / (TR_P_D / TR_P_C))],
            [0.0, 0.0], ["o_l", "o_d"], p)
    return p


def sig4(x):
    return float(f"{x:.4g}")


def report(p, label):
    print(f"{label}:")
    print(f"  tr R  a {tr_R(p, SETUP['a'][0]):.4e} (table 2.80e-03)   b {tr_R(p, SETUP['b'][0]):.4e} (5.62e-03)"
          f"   c {tr_R(p, SETUP['c'][0]):.4e} (5.62e-03, 5.59e-03)   d {tr_R(p, SETUP['d'][0]):.4e} (1.55e-02)")
    pa, pb, pc, pd = (tr_P(p, SETUP[s]) for s in "abcd")
    law = "information sum" if LAW == "information" else "tr L^-1/2, times sqrt(q) for the random-walk steady state"
    print(f"  tr P  a {pa:.4e}  b {pb:.4e}  c {pc:.4e}  d {pd:.4e}  ({law}, P0 = {P0} m^2 I)")
    print(f"  A/C {pa / pc:.3f} (table {TR_P_A / TR_P_C:.3f})   D/C {pd / pc:.3f} (table {TR_P_D / TR_P_C:.3f})"
          f"   B/A {pb / pa:.3f} (table {TR_P_B_OVER_A:.3f}, not fitted)")


TR_P_B_OVER_A = 2.00e-3 / 1.32e-3

if __name__ == "__main__":
    import sys
    if sys.argv[1:] == ["--law", "random-walk"]:
        LAW = "random-walk"
    elif sys.argv[1:]:
        sys.exit("usage: fit_marker_camera.py [--law random-walk]")
    p = fit()
    if LAW == "random-walk":
        print("law: random-walk steady state; fixed: k = %g, c_d = %g, m = %d, d_ref = %g m, P0 = %g m^2 I"
              % (K_PINHOLE, C_D, M, D_REF, P0))
    else:
        print("law: information sum; fixed: rho = f_z/f_xy = %g, c_d = %g, m = %d, d_ref = %g m, P0 = %g m^2 I"
              % (RHO, C_D, M, D_REF, P0))
    print("fitted (full precision):")
    for n in ["f_xy", "rho", "k", "c_l", "o_l", "o_d"]:
        print(f"  {n:5s} = {p[n]:.10g}")
    print(f"  f_z   = {p['rho'] * p['f_xy']:.10g}")
    report(p, "model with the fitted values")
    rounded = {n: sig4(v) for n, v in p.items()}
    print(("header defaults" if LAW == "information" else "rounded") + " (4 significant digits): " + ", ".join(f"{n} = {v:g}" for n, v in rounded.items())
          + f", f_z = {sig4(rounded['rho'] * rounded['f_xy']):g}")
    report(rounded, "model with the rounded defaults")
