"""The pitcher's linear positioner: moves its carriage toward a target at a fixed speed."""

from __future__ import annotations

from ..config.pitch import PositionerConfig


class Positioner:
    """Carriage position along the bat (m from the knob), rate-limited toward a target."""

    def __init__(self, cfg: PositionerConfig, position_m: float | None = None) -> None:
        self.cfg = cfg
        self.position_m = cfg.home_m if position_m is None else self.clamp(position_m)
        self.target_m = self.position_m
        self.t_ns = 0

    def clamp(self, x_m: float) -> float:
        """A position limited to the axis' travel."""
        return min(max(x_m, self.cfg.min_m), self.cfg.max_m)

    def move_to(self, target_m: float) -> bool:
        """Set the target; returns True when it had to be clamped to the travel."""
        self.target_m = self.clamp(target_m)
        return self.target_m != target_m

    def advance_to(self, t_ns: int) -> None:
        """Move for the time up to t_ns."""
        d = self.target_m - self.position_m
        if d or self.position_m == 0.0:  # at its target (most of the time) it stays there
            step = self.cfg.speed_m_s * max(0, t_ns - self.t_ns) * 1e-9
            self.position_m += max(-step, min(step, d))
        self.t_ns = max(self.t_ns, t_ns)

    @property
    def moving(self) -> bool:
        """True while the carriage has not reached its target."""
        return self.position_m != self.target_m

    @property
    def in_position(self) -> bool:
        """True when at rest within tolerance of the target."""
        return not self.moving and abs(self.position_m - self.target_m) <= self.cfg.tolerance_m
