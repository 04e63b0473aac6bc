"""holdfast SIL harness: the simulated ship, sea and thrusters around the compiled holdfast firmware."""

__all__ = ["config"]
