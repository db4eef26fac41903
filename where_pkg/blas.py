"""One BLAS thread for the processes that fuse: the fusion's few small LAPACK calls (the
offsets' and error model's solutions) gain nothing from a second thread, whose busy wait
after each call burns CPU. OpenBLAS reads its setting when numpy is imported, so a script
calls this first; a value the user set is kept."""
import os


def one_blas_thread() -> None:
    """OPENBLAS_NUM_THREADS=1 unless set: before numpy is imported."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
