#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpora (fuzz/corpus/): a few valid encodings
of each input format, so that fuzzing starts from inputs that reach a solve.
The NMPC encoding follows fuzz/fuzz_input.hpp and the order of the reads in
fuzz/nmpc_step_fuzzer.cpp; the QP files follow solve/qp_io.hpp. The reference
QPs (tests/data/qp) are the QP target's other seeds."""
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


class Encoder:
    def __init__(self):
        self.out = bytearray()

    def byte(self, b):
        self.out.append(b & 0xFF)

    def number(self, value, lo, hi):
        """value within [lo, hi] as a 16-bit fraction, else as a raw double."""
        if isinstance(value, float) and math.isnan(value):
            self.byte(240)  # special value 0: NaN
        elif lo <= value <= hi:
            self.byte(0)
            self.out += struct.pack("<H", round((value - lo) / (hi - lo) * 65535))
        else:
            self.byte(192)
            self.out += struct.pack("<d", value)

    def state(self, position, quaternion=(1, 0, 0, 0), forces=3.41, normalise=1):
        for v in position:
            self.number(v, -5, 5)
        for v in quaternion:
            self.number(v, -1, 1)
        for _ in range(3):
            self.number(0.0, -5, 5)
        for _ in range(3):
            self.number(0.0, -10, 10)
        for _ in range(4):
            self.number(forces, -2, 12)
        self.byte(normalise)

    def factor_covariance(self, scale=0.1):
        self.byte(1)
        for i in range(3):
            for j in range(i + 1):
                self.number(scale if i == j else 0.0, -0.3, 0.3)

    def raw_covariance(self, entries):
        self.byte(0)
        for v in entries:
            self.number(v, -1, 1)


def custom_settings(e, perception, max_obstacles, distance_on):
    e.byte(1 | (2 if distance_on else 0))
    for value, lo, hi in [(1.0, 0.05, 3), (0.05, 0, 0.2)]:
        e.number(value, lo, hi)
    e.byte(0)  # sqp_iterations 1
    e.byte(perception)
    for value, lo, hi in [(10.0, 0, 1000), (1e-8, 1e-10, 1e-4), (1e-6, 1e-8, 1e-3), (1.0, 0, 10), (1.0, 0, 2),
                          (0.5, 0, 1), (0.8, 0, 2), (0.3, 0, 1), (1e4, 1, 1e5), (1.0, 0.1, 3), (2.0, 0.1, 5)]:
        e.number(value, lo, hi)
    e.byte(max_obstacles)
    e.number(1e-3, 1e-6, 0.1)
    e.number(1e-6, 1e-9, 1e-3)
    e.byte(199)  # qp.max_iterations 1 + 199 = 200
    e.byte(0)


def nmpc_seeds():
    seeds = {}
    # Default settings, no obstacle, the target at the origin, one hover step.
    e = Encoder()
    e.byte(0)
    e.byte(0)
    e.byte(0)
    e.number(0.0, -5, 5), e.number(0.0, -5, 5), e.number(0.0, -5, 5)
    e.byte(0)  # one step
    e.byte(0)
    e.state((0.4, 0.2, 2.0))
    e.factor_covariance()
    seeds["hover_default"] = e.out
    # Distance rows on, one obstacle, a moving target's prediction, three steps.
    e = Encoder()
    e.byte(2)
    e.byte(1)
    for v in (1.5, 0.0, 1.5):
        e.number(v, -5, 5)
    e.number(0.4, -0.5, 2)
    e.byte(1)
    for k in range(21):
        for v in (0.05 * k, 0.0, 0.0):
            e.number(v, -5, 5)
    e.byte(2)  # three steps
    for position in [(0.5, 0.3, 2.0), (0.6, 0.3, 2.1), (0.7, 0.4, 2.0)]:
        e.byte(0)
        e.state(position)
        e.factor_covariance(0.05)
    seeds["distance_rows_moving_target"] = e.out
    # Fuzzed-settings path (TraceR, two obstacles allowed), then bad input: a
    # NaN state, an asymmetric covariance, a rejected target, a reset.
    e = Encoder()
    custom_settings(e, perception=2, max_obstacles=2, distance_on=True)
    e.byte(0)
    e.byte(0)
    for v in (0.0, 0.0, 0.0):
        e.number(v, -5, 5)
    e.byte(3)  # four steps
    e.byte(0)
    e.state((float("nan"), 0.2, 2.0))
    e.factor_covariance()
    e.byte(0)
    e.state((0.4, 0.2, 2.0))
    e.raw_covariance([0.01, 0.001, 0, 0, 0.01, 0, 0, 0, 0.01])
    e.byte(1)  # a new target first: NaN
    e.byte(0)
    e.number(float("nan"), -5, 5), e.number(0.0, -5, 5), e.number(0.0, -5, 5)
    e.state((0.4, 0.2, 2.0))
    e.factor_covariance()
    e.byte(3)  # a valid target again, and a reset
    e.byte(0)
    e.number(0.0, -5, 5), e.number(0.0, -5, 5), e.number(0.0, -5, 5)
    e.state((1.0, -1.0, 1.0), forces=8.0)
    e.factor_covariance()
    seeds["trace_r_bad_inputs"] = e.out
    # Determinant objective, a tilted start with rotor forces out of bounds.
    e = Encoder()
    custom_settings(e, perception=3, max_obstacles=0, distance_on=False)
    e.byte(0)
    e.byte(0)
    e.number(1.0, -5, 5), e.number(0.0, -5, 5), e.number(0.0, -5, 5)
    e.byte(1)
    for quaternion in [(0.9, 0.3, 0.1, 0.0), (0.7, 0.0, 0.7, 0.0)]:
        e.byte(0)
        e.state((0.0, 0.5, 2.5), quaternion=quaternion, forces=-1.0)
        e.factor_covariance(0.2)
    seeds["determinant_out_of_bounds"] = e.out
    return seeds


def qp_file(H, g, A, lb, ub, lbA, ubA):
    n, m = len(g), len(A)
    out = bytearray(struct.pack("<ii", n, m))
    for values in [sum(H, []), g, sum(A, []), lb, ub, lbA, ubA]:
        out += struct.pack("<%dd" % len(values), *values)
    return out


def qp_seeds():
    inf = 1e20
    return {
        # Strictly convex, one active row.
        "convex_one_row.qp": qp_file([[2, 0.5], [0.5, 1]], [-1, -1], [[1, 1]], [-inf, -inf], [inf, inf], [-inf], [0.5]),
        # LP-like: zero Hessian block, box and an equality row.
        "lp_like_equality.qp": qp_file([[1, 0, 0], [0, 0, 0], [0, 0, 0]], [0, -1, 1], [[1, 1, 1], [1, -1, 0]],
                                       [-1, -1, -1], [1, 1, 1], [0.5, -inf], [0.5, 0.2]),
        # Infeasible rows: x1 + x2 ≥ 3 within the unit box.
        "infeasible_rows.qp": qp_file([[1, 0], [0, 1]], [0, 0], [[1, 1]], [0, 0], [1, 1], [3], [inf]),
        # Nearly parallel rows, wide scales.
        "parallel_rows.qp": qp_file([[1e3, 0], [0, 1e-3]], [1, -1], [[1, 1], [1, 1 + 1e-9], [1e6, 1e6]],
                                    [-10, -10], [10, 10], [-1, -1, -1e6], [1, 1, 2e6]),
    }


def write(folder, seeds):
    os.makedirs(folder, exist_ok=True)
    for name, data in seeds.items():
        with open(os.path.join(folder, name), "wb") as f:
            f.write(bytes(data))


if __name__ == "__main__":
    write(os.path.join(HERE, "corpus", "nmpc_step"), nmpc_seeds())
    write(os.path.join(HERE, "corpus", "qp_file"), qp_seeds())
