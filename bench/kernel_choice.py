"""How to compile where's hot loops, measured: one kernel (SensorViews.probability, the view
test every pair and every witness needs) four ways, per call, at the sizes a frame has.

- numpy: the reference (kernels.py), a dozen array operations a call;
- numba: the compiled kernel where_pkg uses (_compiled.py);
- C: the same loop in C, built here with the system's C compiler and called through ctypes
  (the cost of a C extension without its build step in catkin);
- Python: the same loop over Python floats (a scalar path for small frames).

Each is checked against the reference first. Prints a Markdown table of the median of
--repeats timings (each at least 0.2 s of calls).

Run: tools/env.sh python3 bench/kernel_choice.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import ctypes
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats  # noqa: E402
from where_pkg.fusion.where import kernels  # noqa: E402
from where_pkg.fusion.where.visibility import SensorViews  # noqa: E402
from where_pkg.layout import load_layout  # noqa: E402

SIZES = (10, 100, 1000)
#: The loop of _compiled._probability_one (horizontal view, depth range), in C; ``frustum``
#: is SensorViews.packed, 18 numbers a sensor.
C_SOURCE = r"""
#include <math.h>
#include <stdint.h>
static double ndtr(double x) { return 0.5 * erfc(-x / M_SQRT2); }
void view_probability(const double *points, const int64_t *sensors, const double *sigma,
                      int64_t n, const double *frustum, double t_sigma, double r_sigma,
                      double margin, double *out) {
  for (int64_t k = 0; k < n; k++) {
    const double *f = frustum + 18 * sensors[k];
    double rx = points[3 * k] - f[0], ry = points[3 * k + 1] - f[1];
    double rz = points[3 * k + 2] - f[2];
    double x = fabs(f[3] * rx + f[4] * ry + f[5] * rz);
    double z = f[9] * rx + f[10] * ry + f[11] * rz;
    double rng = sqrt(rx * rx + ry * ry);
    double spread = sqrt(sigma[k] * sigma[k] + t_sigma * t_sigma
                         + (r_sigma * rng) * (r_sigma * rng));
    double side = (f[12] * z - x) * f[13];
    out[k] = ndtr((side + margin) / spread) * ndtr((z - f[16] + margin) / spread)
             * ndtr((f[17] - z + margin) / spread);
  }
}
"""


def c_kernel(folder: str, views: SensorViews):
    """The C loop, compiled into ``folder``, as a function like SensorViews.probability;
    None without a C compiler."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        return None
    source, library = os.path.join(folder, "view.c"), os.path.join(folder, "libview.so")
    with open(source, "w") as handle:
        handle.write(C_SOURCE)
    subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", library, source, "-lm"],
                   check=True)
    lib = ctypes.CDLL(library)
    double_p, int_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int64)
    lib.view_probability.argtypes = [double_p, int_p, double_p, ctypes.c_int64, double_p,
                                     ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                     double_p]

    def probability(points, sensors, sigma):
        points = np.ascontiguousarray(points, dtype=float)
        sensors = np.ascontiguousarray(sensors, dtype=np.int64)
        sigma = np.ascontiguousarray(sigma, dtype=float)
        out = np.empty(len(sensors))
        lib.view_probability(points.ctypes.data_as(double_p), sensors.ctypes.data_as(int_p),
                             sigma.ctypes.data_as(double_p), len(sensors),
                             views.packed.ctypes.data_as(double_p), views.translation_sigma,
                             views.rotation_sigma, views.view_margin,
                             out.ctypes.data_as(double_p))
        return out
    return probability


def python_kernel(views: SensorViews):
    """The loop over Python floats."""
    rows = views.packed.tolist()
    t2, r, margin = views.translation_sigma ** 2, views.rotation_sigma, views.view_margin

    def ndtr(x):
        return 0.5 * math.erfc(-x / math.sqrt(2.0))

    def probability(points, sensors, sigma):
        out = []
        for (px, py, pz), s, sg in zip(points.tolist(), sensors.tolist(), sigma.tolist()):
            f = rows[s]
            rx, ry, rz = px - f[0], py - f[1], pz - f[2]
            x = abs(f[3] * rx + f[4] * ry + f[5] * rz)
            z = f[9] * rx + f[10] * ry + f[11] * rz
            spread = math.sqrt(sg * sg + t2 + (r * math.sqrt(rx * rx + ry * ry)) ** 2)
            side = (f[12] * z - x) * f[13]
            out.append(ndtr((side + margin) / spread) * ndtr((z - f[16] + margin) / spread)
                       * ndtr((f[17] - z + margin) / spread))
        return np.array(out)
    return probability


def with_choice(choice: str, views: SensorViews):
    def probability(points, sensors, sigma):
        kernels.use(choice)
        return views.probability(points, sensors, sigma)
    return probability


def per_call_us(call, args, min_seconds=0.2) -> float:
    call(*args)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_seconds:
        call(*args)
        count += 1
    return 1e6 * (time.perf_counter() - start) / count


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_repeats(parser, default=5)
    args = parser.parse_args(argv)
    if kernels.compiled() is None:
        print("numba is not installed (or WHERE_KERNELS=numpy): nothing to compare")
        return 1
    views = SensorViews(load_layout(os.path.join(ROOT, "config", "paper.yaml")), 0.15, 0.05,
                        math.radians(1.0))
    rng = np.random.default_rng(1)
    with tempfile.TemporaryDirectory() as folder:
        ways = {"numpy": with_choice("numpy", views), "numba": with_choice("compiled", views),
                "C via ctypes": c_kernel(folder, views), "Python scalars": python_kernel(views)}
        ways = {name: call for name, call in ways.items() if call is not None}
        rows = []
        for n in SIZES:
            inputs = (rng.uniform([0, -3, 0.5], [5, 3, 1.5], (n, 3)), rng.integers(0, 4, n),
                      rng.uniform(0.05, 0.3, n))
            reference = ways["numpy"](*inputs)
            for name, call in ways.items():
                if not np.allclose(call(*inputs), reference, rtol=1e-12, atol=1e-14):
                    raise SystemExit(f"{name} differs from the numpy reference at {n} points")
            rows.append((n, {name: statistics.median(per_call_us(call, inputs)
                                                     for _ in range(args.repeats))
                             for name, call in ways.items()}))
        kernels.use("compiled")
    print(f"SensorViews.probability, paper layout; µs per call, median of {args.repeats} "
          f"run(s); numba's kernels loaded in {kernels.load_seconds:.2f} s\n")
    names = list(rows[0][1])
    print("| points | " + " | ".join(f"{name} µs" for name in names) + " |")
    print("|---:|" + "---:|" * len(names))
    for n, figures in rows:
        print(f"| {n} | " + " | ".join(f"{figures[name]:.1f}" for name in names) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
