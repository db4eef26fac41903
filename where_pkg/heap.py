"""Keep a long-running process's start-up objects out of the garbage collector's full passes.

What start-up builds (modules; rospy's, numpy's and numba's objects: some 130,000 in
where_fusion) lives until the process ends, yet each full pass of the collector walks it
all: about 75 ms on the bench machine, with the GIL held, so every thread of the process
waits. Under load one came every second or two and was where_fusion's p99; in where_fuse
the passes took 5 % of a stream's time.
"""
import gc


def freeze_start_up() -> None:
    """Collect once, then move every object alive now to the collector's permanent
    generation (``gc.freeze``). Called once the process is built (its rule, kernels, topics),
    before its loop."""
    gc.collect()
    gc.freeze()
