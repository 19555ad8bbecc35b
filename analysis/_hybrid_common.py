"""Report helpers shared by the hybrid-trajectory scenarios (window passage planar and 3D,
ceiling flight): the JSON traces the acceptance checks read, and the input-profile panels."""

from __future__ import annotations

import numpy as np

from slung_ctrl.verify.results import jsonable  # noqa: F401  (re-exported: the scripts' JSON summaries)


def trace(t, x_l, x_q, tension, mode) -> dict:
    """Equal-length lists t, x_L, x_Q, tension, mode of a planned or simulated run (9 decimals)."""
    return {"t": np.round(t, 9).tolist(), "x_L": np.round(x_l, 9).tolist(), "x_Q": np.round(x_q, 9).tolist(),
            "tension": np.round(tension, 9).tolist(), "mode": [str(m) for m in mode]}


def profile_panels(fig, t, sample, slack_intervals=(), limits=None, *, moment_norm: bool = False) -> list:
    """Tension, thrust and moment of a plan sample on the bottom row (2 x 3 grid) of ``fig``.

    Slack intervals are shaded; ``limits`` (an InputLimits) draws the thrust and moment limits;
    ``moment_norm`` plots |M| (3D). Returns the three axes.
    """
    axes = []
    labels = [("tension", "tension T [N]"), ("thrust", "thrust f [N]"),
              ("moment", "|M| [N m]" if moment_norm else "moment M [N m]")]
    for j, (key, lab) in enumerate(labels):
        a = fig.add_subplot(2, 3, 4 + j)
        y = getattr(sample, key)
        a.plot(t, np.linalg.norm(y, axis=-1) if moment_norm and key == "moment" else y, "k-", lw=1)
        for (ta, tb) in slack_intervals:
            a.axvspan(ta, tb, color="orange", alpha=0.3)
        if limits is not None and key == "thrust" and np.isfinite(limits.thrust_max):
            a.axhline(limits.thrust_max, color="r", ls="--", lw=0.8)
        if limits is not None and key == "moment" and np.isfinite(limits.moment_max):
            for sign in ((1.0,) if moment_norm else (1.0, -1.0)):
                a.axhline(sign * limits.moment_max, color="r", ls="--", lw=0.8)
        a.set_xlabel("t [s]")
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        axes.append(a)
    return axes
