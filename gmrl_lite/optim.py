"""Placeholder while the GM core is written (replaced before the first commit)."""

METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")


class GMAdam:  # pragma: no cover - placeholder
    pass


class GradientMonitor:  # pragma: no cover - placeholder
    pass
