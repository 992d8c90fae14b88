"""Exceptions raised by lpjax, each naming what went wrong and where."""


class LPError(RuntimeError):
    """Base class of lpjax run-time errors."""


class NonFiniteStateError(LPError):
    """A run produced a non-finite value; carries the step, time and particle."""

    def __init__(self, step: int, time: float, particle: int, field: str):
        self.step, self.time, self.particle, self.field = step, time, particle, field
        super().__init__(
            f"non-finite {field} at step {step}, t = {time:.6g}, particle {particle}; "
            "the run was stopped and the last finite state kept (try a smaller CFL or "
            "higher resolution)"
        )


class NonPhysicalStateError(LPError):
    """The fallback ladder (order 2, 1, 0) could not keep a particle physical; with
    ``ladder=False`` (a scheme without one, the SPH baseline) a particle left the EOS's
    physical range."""

    def __init__(self, step: int, time: float, particle: int, detail: str, ladder: bool = True):
        self.step, self.time, self.particle, self.detail = step, time, particle, detail
        after = ", even after falling back to order 0" if ladder else ""
        super().__init__(
            f"non-physical state ({detail}) at step {step}, t = {time:.6g}, particle "
            f"{particle}{after}; the run was stopped"
        )
