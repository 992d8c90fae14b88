"""Plots of 1D particle profiles (matplotlib, headless).

matplotlib is imported, and switched to the non-interactive Agg backend, only when a
plot is drawn, so importing lpjax never touches matplotlib.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["plot_profiles"]

#: Axis labels of the fields lpjax usually plots; other names are used as they are.
LABELS = {
    "rho": r"density $\rho$",
    "u": r"velocity $u$",
    "P": r"pressure $P$",
    "V": r"specific volume $V$",
    "e": r"internal energy $e$",
    "m": r"mass $m$",
}


def plot_profiles(x, fields: Mapping[str, object], exact: Mapping[str, object] | None,
                  path, title: str = "") -> Path:
    """Plot each field against x, one panel per field, and save the figure to ``path``.

    Args:
        x: particle positions, shape (N,).
        fields: ``{name: values}`` with values of shape (N,), drawn as markers in the
            order given (e.g. ``{"rho": ..., "u": ..., "P": ...}``).
        exact: ``None``, or reference curves ``{name: values}`` drawn as lines in the
            panel of the same name (names not in ``fields`` are ignored).  The curves
            are drawn against ``exact["x"]`` if that key is present (e.g. a finer grid),
            else against ``x``.
        path: output file; its suffix picks the format (``.png``, ``.pdf``, ...).
            Parent directories are created.
        title: figure title.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    x = np.asarray(x, dtype=float)
    names = list(fields)
    if not names:
        raise ValueError("plot_profiles: no fields to plot")
    order = np.argsort(x, kind="stable")
    xe = None
    if exact is not None:
        xe = np.asarray(exact["x"], dtype=float) if "x" in exact else x
    xe_order = None if xe is None else np.argsort(xe, kind="stable")

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(names), 1, sharex=True, squeeze=False,
                             figsize=(7.0, 2.3 * len(names) + 0.6))
    try:
        for ax, name in zip(axes[:, 0], names):
            y = np.asarray(fields[name], dtype=float)
            if y.shape != x.shape:
                raise ValueError(
                    f"plot_profiles: field {name!r} has shape {y.shape}, x has {x.shape}")
            ax.plot(x[order], y[order], ".", ms=3, color="C0", label="lpjax")
            if exact is not None and name in exact:
                ye = np.asarray(exact[name], dtype=float)
                if ye.shape != xe.shape:
                    raise ValueError(
                        f"plot_profiles: exact {name!r} has shape {ye.shape}, "
                        f"its x has {xe.shape}")
                ax.plot(xe[xe_order], ye[xe_order], "-", lw=1.0, color="k", label="exact")
            ax.set_ylabel(LABELS.get(name, name))
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(loc="best", fontsize="small")
        axes[-1, 0].set_xlabel("x")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)
    return path
