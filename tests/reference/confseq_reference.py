#!/usr/bin/env python3
"""Independent reference values (SciPy) for the beta-mixture confidence sequences of the
sequential checks (src/stats/confseq.rs).

For S successes in n draws, prior Beta(a, b) and a candidate mean p, the mixture martingale is

    M_n(p) = B(a + S, b + n - S) / (B(a, b) p^S (1 - p)^(n - S))

and the confidence sequence at level alpha is {p : M_n(p) < 1/alpha}. Its ends are the two roots
of ln M_n(p) = ln(1/alpha) either side of S/n, found here with scipy.special.betaln and
scipy.optimize.brentq (the Rust code uses its own log-gamma and bisection). Writes
confseq_reference.json next to this script; floats with Python's repr.
"""
import json
import math
import os
import platform

import scipy
from scipy.optimize import brentq
from scipy.special import betaln

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "confseq_reference.json")
PRIOR_DRAWS = 10.0


def ln_m(a, b, s, n, p):
    f = n - s
    lik = (s * math.log(p) if s else 0.0) + (f * math.log1p(-p) if f else 0.0)
    return betaln(a + s, b + f) - betaln(a, b) - lik


def interval(a, b, s, n, alpha):
    t = math.log(1.0 / alpha)
    p_hat = s / n
    g = lambda p: ln_m(a, b, s, n, p) - t
    tiny = 1e-300
    if s == 0:
        lo = 0.0
    else:
        lo = brentq(g, tiny, p_hat, xtol=1e-300, rtol=1e-15, maxiter=500)
    below_one = 1.0 - 2.0**-53  # the largest double below 1
    if s == n:
        hi = 1.0
    elif g(below_one) < 0:
        hi = below_one  # inside up to the last double before 1 (M_n(1) is infinite)
    else:
        hi = brentq(g, p_hat, below_one, xtol=1e-300, rtol=1e-15, maxiter=500)
    return lo, hi


def centred(b0):
    return PRIOR_DRAWS * b0, PRIOR_DRAWS * (1.0 - b0)


cases = []
priors = {
    "centred(0.1)": centred(0.1),
    "centred(0.01)": centred(0.01),
    "centred(0.95)": centred(0.95),
    "centred(0.5)": centred(0.5),
    "jeffreys": (0.5, 0.5),
}
pairs = [(0, 10), (0, 299), (3, 50), (12, 200), (37, 1000), (200, 200), (950, 1000), (5000, 100000), (1, 16), (63, 64)]
for name, (a, b) in priors.items():
    for s, n in pairs:
        for alpha in (0.05, 0.01):
            lo, hi = interval(a, b, s, n, alpha)
            cases.append({"prior": name, "a": a, "b": b, "s": s, "n": n, "alpha": alpha, "lower": lo, "upper": hi})

# Quantile orders: the smallest count u whose lower end exceeds q, the largest order l whose
# count l - 1 has its upper end below q (prior centred at q), by brute force over the counts.
orders = []
for n, q, conf in [(400, 0.9, 0.95), (1000, 0.95, 0.95), (1000, 0.99, 0.99), (64, 0.5, 0.95), (5000, 0.5, 0.99)]:
    a, b = centred(q)
    alpha = 1.0 - conf
    u = next((k for k in range(1, n + 1) if interval(a, b, k, n, alpha)[0] > q), None)
    l = next((k for k in range(n, 0, -1) if interval(a, b, k - 1, n, alpha)[1] < q), None)
    orders.append({"n": n, "q": q, "conf": conf, "upper_order": u, "lower_order": l})

json.dump(
    {
        "meta": {"python": platform.python_version(), "scipy": scipy.__version__, "prior_draws": PRIOR_DRAWS},
        "intervals": cases,
        "quantile_orders": orders,
    },
    open(OUT, "w"),
    indent=1,
)
print(f"wrote {len(cases)} intervals and {len(orders)} quantile orders to {OUT}")
