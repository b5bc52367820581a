#!/usr/bin/env python3
"""Independent reference values (NumPy/SciPy) for the quadrotor LQR-with-integral
design and the associated filter-form Riccati / Lyapunov quantities.

Writes design_reference.json next to this script. Floats are written with
Python's repr (shortest round-trip form, <= 17 significant digits); matrices
are row-major lists of lists; eigenvalues are sorted by (real, imag).
"""
import json
import os
import platform

import numpy as np
import scipy
import scipy.linalg as sla

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "design_reference.json")

# ---------------------------------------------------------------- model
M, IXX, IYY, IZZ = 1.5, 0.025, 0.025, 0.04
N, NU = 12, 4
# state: [e_zI, e_phiI, e_thetaI, e_psiI, z, phi, theta, psi, zdot, p, q, r]
A = np.zeros((N, N))
for i in range(4):
    A[i, 4 + i] = 1.0
    A[4 + i, 8 + i] = 1.0
B = np.zeros((N, NU))
B[8, 0] = 1.0 / M
B[9, 1] = 1.0 / IXX
B[10, 2] = 1.0 / IYY
B[11, 3] = 1.0 / IZZ
Q = np.diag([350.0] * 4 + [10.0] * 4 + [1.0] * 4)
R = np.eye(NU)

NU_ROB = 0.1
Q_V = ((NU_ROB + 1.0) / NU_ROB) * np.eye(N)
R_V = (NU_ROB / (NU_ROB + 1.0)) * np.eye(N)

K_PAPER = np.array([
    [17.3, 0, 0, 0, 15.7, 0, 0, 0, 5.4, 0, 0, 0],
    [0, 5.3, 0, 0, 0, 2.61, 0, 0, 0, 0.425, 0, 0],
    [0, 0, 5.3, 0, 0, 0, 2.61, 0, 0, 0, 0.425, 0],
    [0, 0, 0, 5.3, 0, 0, 0, 2.61, 0, 0, 0, 0.68],
], dtype=float)

CHANNELS = ["z", "roll", "pitch", "yaw"]


# ---------------------------------------------------------------- helpers
def mat(x):
    return [[float(v) for v in row] for row in np.asarray(x)]


def vec(x):
    return [float(v) for v in np.asarray(x).ravel()]


def eigs(x):
    ev = np.linalg.eigvals(x)
    ev = sorted(ev, key=lambda c: (c.real, c.imag))
    return {"real": [float(c.real) for c in ev], "imag": [float(c.imag) for c in ev]}


def maxabs(x):
    return float(np.max(np.abs(x)))


def lv_quantities(a_ref):
    """Filter-form CARE  P A^T + A P - P R_v^-1 P + Q_v = 0  and derived data."""
    p_v = sla.solve_continuous_are(a_ref.T, np.eye(N), Q_V, R_V)
    r_v_inv = np.linalg.inv(R_V)
    res = p_v @ a_ref.T + a_ref @ p_v - p_v @ r_v_inv @ p_v + Q_V
    l_v = p_v @ r_v_inv
    p_t = np.linalg.inv(p_v)
    a_v = a_ref - l_v
    id_res = a_v.T @ p_t + p_t @ a_v + r_v_inv + p_t @ Q_V @ p_t
    return {
        "P_v": mat(p_v),
        "P_v_symmetry_max_abs": maxabs(p_v - p_v.T),
        "P_v_min_eig": float(np.min(np.linalg.eigvalsh(0.5 * (p_v + p_v.T)))),
        "L_v": mat(l_v),
        "L_v_diag": vec(np.diag(l_v)),
        "riccati_residual_max_abs": maxabs(res),
        "P_tilde": mat(p_t),
        "A_v": mat(a_v),
        "A_v_eigenvalues": eigs(a_v),
        "P_tilde_identity_residual_max_abs": maxabs(id_res),
    }


def channel_gains(k):
    out = {}
    for j, name in enumerate(CHANNELS):
        out[name] = [float(k[j, j]), float(k[j, 4 + j]), float(k[j, 8 + j])]
    return out


# ---------------------------------------------------------------- 1. LQR
P = sla.solve_continuous_are(A, B, Q, R)
K = np.linalg.solve(R, B.T @ P)
care_res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
A_REF = A - B @ K
off_channel = K.copy()
for j in range(4):
    for c in (j, 4 + j, 8 + j):
        off_channel[j, c] = 0.0

lqr = {
    "P": mat(P),
    "K": mat(K),
    "K_off_channel_max_abs": maxabs(off_channel),
    "care_residual_max_abs": maxabs(care_res),
    "A_cl": mat(A_REF),
    "A_cl_eigenvalues": eigs(A_REF),
}

# ---------------------------------------------------------------- 2. L_v
lv_computed = lv_quantities(A_REF)

# ---------------------------------------------------------------- 3. Lyapunov
X = sla.solve_continuous_lyapunov(A_REF.T, -np.eye(N))
lyap = {
    "X": mat(X),
    "residual_max_abs": maxabs(A_REF.T @ X + X @ A_REF + np.eye(N)),
}

# ---------------------------------------------------------------- 4. paper gain
A_REF_PAPER = A - B @ K_PAPER
lqr_paper = {
    "K": mat(K_PAPER),
    "A_cl": mat(A_REF_PAPER),
    "A_cl_eigenvalues": eigs(A_REF_PAPER),
    "lv": lv_quantities(A_REF_PAPER),
}

# ---------------------------------------------------------------- assemble
result = {
    "meta": {
        "generator": "tests/reference/design_reference.py",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "state_order": ["e_zI", "e_phiI", "e_thetaI", "e_psiI", "z", "phi",
                        "theta", "psi", "zdot", "p", "q", "r"],
        "eigenvalue_sort": "ascending by (real, imag)",
        "float_format": "Python repr (shortest round-trip, <=17 sig. digits)",
    },
    "params": {
        "m": M, "Ixx": IXX, "Iyy": IYY, "Izz": IZZ,
        "Q_diag": vec(np.diag(Q)), "R": mat(R),
        "nu": NU_ROB, "Q_v_scalar": float(Q_V[0, 0]), "R_v_scalar": float(R_V[0, 0]),
    },
    "A": mat(A),
    "B": mat(B),
    "lqr": lqr,
    "lv_computed": lv_computed,
    "lyap_classical": lyap,
    "lqr_paper": lqr_paper,
    "channel_gains": {
        "order": ["k_integral", "k_position", "k_rate"],
        "lqr": channel_gains(K),
        "paper": channel_gains(K_PAPER),
    },
}

with open(OUT, "w") as f:
    json.dump(result, f, indent=1, allow_nan=False)
    f.write("\n")

if __name__ == "__main__":
    print("wrote", OUT)
    np.set_printoptions(precision=6, suppress=True, linewidth=150)
    for ch, g in result["channel_gains"]["lqr"].items():
        print(f"K {ch:5s}", np.array(g))
    print("K off-channel max", lqr["K_off_channel_max_abs"])
    print("CARE residual", lqr["care_residual_max_abs"])
    print("eig(A-BK)", np.sort_complex(np.linalg.eigvals(A_REF)))
    print("L_v diag", np.array(lv_computed["L_v_diag"]))
    print("Pv residual", lv_computed["riccati_residual_max_abs"],
          "Ptilde identity residual", lv_computed["P_tilde_identity_residual_max_abs"],
          "Pv sym", lv_computed["P_v_symmetry_max_abs"], "Pv min eig", lv_computed["P_v_min_eig"])
    print("eig(A_v)", np.array(lv_computed["A_v_eigenvalues"]["real"]),
          np.array(lv_computed["A_v_eigenvalues"]["imag"]))
    print("lyap residual", lyap["residual_max_abs"])
    print("paper eig(A-BK)", np.array(lqr_paper["A_cl_eigenvalues"]["real"]),
          np.array(lqr_paper["A_cl_eigenvalues"]["imag"]))
    pl = lqr_paper["lv"]
    print("paper L_v diag", np.array(pl["L_v_diag"]))
    print("paper Pv residual", pl["riccati_residual_max_abs"],
          "identity residual", pl["P_tilde_identity_residual_max_abs"])
    print("paper eig(A_v)", np.array(pl["A_v_eigenvalues"]["real"]),
          np.array(pl["A_v_eigenvalues"]["imag"]))
