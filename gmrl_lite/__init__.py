"""gmrl_lite: Gradient Monitored Reinforcement Learning, small and readable.

The gradient-monitoring optimizer (`GMAdam`) and the monitor that masks the
gradients of any torch optimizer (`GradientMonitor`) are the core; the robot
cell, the trainers, statistics, plots and widgets are built on them.
"""

from gmrl_lite import envs  # noqa: F401  (registers gmrl_lite/RobotCell-v0)
from gmrl_lite.optim import METHODS, GMAdam, GradientMonitor

__version__ = "0.1.0"
__all__ = ["METHODS", "GMAdam", "GradientMonitor", "__version__"]
