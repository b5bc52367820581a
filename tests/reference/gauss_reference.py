"""The first 16 standard normals of stream(sample seed 12345, process 7), re-implemented from
docs/model.md §3.7 alone (SplitMix64, the 256-layer ziggurat with Doornik's disjoint bits):

    python3 tests/reference/gauss_reference.py

Python's math.exp/log/sqrt/erfc may differ from libm's in the last bit, so the values agree with
quadmc's to about 1e-15, not necessarily bit for bit (src/numerics/gauss.rs pins the bits)."""

import math

M = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15


def splitmix64(x):
    z = (x + GOLDEN) & M
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
    return z ^ (z >> 31)


class Stream:
    def __init__(self, seed, process):
        self.s = splitmix64(seed ^ splitmix64(process))

    def next(self):
        z = splitmix64(self.s)
        self.s = (self.s + GOLDEN) & M
        return z


f = lambda x: math.exp(-0.5 * x * x)
R = 3.6541528853610088
V = R * f(R) + math.sqrt(math.pi / 2) * math.erfc(R / math.sqrt(2))
X = [0.0] * 257
F = [0.0] * 257
X[0], X[1] = V / f(R), R
for i in range(1, 255):
    X[i + 1] = math.sqrt(-2 * math.log(V / X[i] + f(X[i])))
X[256] = 0.0
for i in range(257):
    F[i] = f(X[i])
F[256] = 1.0


def u01(w):
    return (w >> 11) * 2.0**-53


def normal(st):
    while True:
        b = st.next()
        i = b & 0xFF
        sign = -1.0 if b & 0x100 else 1.0
        x = u01(b) * X[i]
        if x < X[i + 1]:
            return sign * x
        if i == 0:
            while True:
                x = -math.log(((st.next() >> 11) + 1) * 2.0**-53) / R
                y = -math.log(((st.next() >> 11) + 1) * 2.0**-53)
                if y + y > x * x:
                    return sign * (R + x)
        if F[i] + (F[i + 1] - F[i]) * u01(st.next()) < f(x):
            return sign * x


st = Stream(12345, 7)
print(", ".join(repr(normal(st)) for _ in range(16)))
