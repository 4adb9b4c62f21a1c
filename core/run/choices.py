"""The named choices of a run (dances, retargeting methods, modes), in a module that imports
nothing: the command line builds its parsers (and ``--help``) from them without loading numpy,
scipy or an engine."""

#: The retargeting methods :class:`dancebench.run.pipeline.DanceInputs` accepts.
RETARGET_METHODS = ("analytic", "optimised")
#: The dances :class:`dancebench.run.pipeline.DanceInputs` accepts, the default first.
DANCES = ("refined", "standing", "paper")
#: The modes a backend plays a trajectory in.
MODES = ("kinematic", "dynamic")
#: ``--mode`` choices -> the modes they run
MODE_CHOICES = {"kinematic": ("kinematic",), "dynamic": ("dynamic",), "both": MODES}
