#!/usr/bin/env python3
"""Reference Sobol' indices from SALib for the pick-freeze estimators of quadmc
(src/stats/sobol.rs): first-order (Saltelli et al. 2010) and total (Jansen 1999)
indices of SALib.analyze.sobol.analyze(..., calc_second_order=False) on given
base matrices A and B.

Writes sobol_reference.json next to this script: for each case the matrices A
and B (row-major, N rows), the groups (each a list of 0-based columns), the
responses Y in SALib's layout (row after row: A, A_B^(1), ..., A_B^(g), B) and
SALib's S1 and ST. Floats are written with Python's repr (shortest round trip).
"""
import json
import os
import platform
import importlib.metadata as metadata

import numpy as np
from SALib.analyze import sobol

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "sobol_reference.json")


def ishigami(u, a=7.0, b=0.1):
    x = np.pi * (2.0 * u - 1.0)
    return np.sin(x[0]) + a * np.sin(x[1]) ** 2 + b * x[2] ** 4 * np.sin(x[0])


def g_function(u, a=(0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0)):
    a = np.asarray(a)
    return float(np.prod((np.abs(4.0 * u - 2.0) + a) / (1.0 + a)))


def case(name, f, n, k, groups, seed):
    rng = np.random.default_rng(seed)
    A = rng.random((n, k))
    B = rng.random((n, k))
    y = []
    for j in range(n):
        y.append(f(A[j]))
        for g in groups:
            p = A[j].copy()
            p[g] = B[j, g]
            y.append(f(p))
        y.append(f(B[j]))
    Y = np.asarray(y, dtype=float)
    labels = [None] * k
    for i, g in enumerate(groups):
        for c in g:
            labels[c] = f"group{i}"
    problem = {"num_vars": k, "names": [f"x{c}" for c in range(k)], "bounds": [[0.0, 1.0]] * k}
    if any(len(g) > 1 for g in groups):
        problem["groups"] = labels
    S = sobol.analyze(problem, Y, calc_second_order=False, num_resamples=100, seed=1)
    return {
        "name": name,
        "n": n,
        "k": k,
        "groups": groups,
        "a": A.tolist(),
        "b": B.tolist(),
        "y": Y.tolist(),
        "s1": [float(v) for v in S["S1"]],
        "st": [float(v) for v in S["ST"]],
    }


cases = [
    case("ishigami", ishigami, 256, 3, [[0], [1], [2]], 11),
    case("g_function_grouped", g_function, 128, 8, [[0, 1], [2, 3, 4], [5, 6, 7]], 12),
    case("g_function", g_function, 64, 8, [[c] for c in range(8)], 13),
]
meta = {
    "python": platform.python_version(),
    "numpy": metadata.version("numpy"),
    "salib": metadata.version("SALib"),
}
with open(OUT, "w") as fh:
    json.dump({"meta": meta, "cases": cases}, fh, indent=1)
    fh.write("\n")
print(f"wrote {OUT}")
