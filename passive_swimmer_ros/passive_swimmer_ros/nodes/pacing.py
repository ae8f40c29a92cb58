"""Real-time pacing of the simulator's output (no ROS).

Output step at simulation time t is due on the wall clock at ``wall0 + (t - t0) / rtf`` for an
anchor (t0, wall0) set when a swim starts (or re-set after a pause, a new rate or real-time
factor).  With rtf = 0 nothing waits.  Batches are sized so that one batch spans about
``BATCH_WALL`` seconds of wall time (fewer wake-ups at high rates, prompt requests).
"""
from __future__ import annotations

import time

BATCH_WALL = 0.002          # s of wall time per paced batch
FLAT_OUT_BATCH = 2000       # outputs per batch when rtf = 0
CLOCK_BATCH = 1000          # outputs per batch when following an external /clock


class Pacer:
    def __init__(self):
        self.anchor: tuple[float, float] | None = None     # (simulation time, wall monotonic)

    def reset(self) -> None:
        """Pace from the next output on (after a pause the stamps lag the wall clock)."""
        self.anchor = None

    def anchor_at(self, t: float, wall: float) -> None:
        self.anchor = (float(t), float(wall))

    @staticmethod
    def batch_size(rate: float, rtf: float, external_clock: bool) -> int:
        if external_clock:
            return CLOCK_BATCH
        if rtf > 0:
            return max(1, int(round(BATCH_WALL * rate * rtf)))
        return FLAT_OUT_BATCH

    def due(self, t: float, rtf: float) -> float | None:
        """Wall (monotonic) time at which output t is due; None = now (rtf 0)."""
        if rtf <= 0:
            return None
        if self.anchor is None:
            self.anchor = (float(t), time.monotonic())
        return self.anchor[1] + (float(t) - self.anchor[0]) / rtf
