"""The golden check's knowledge of what it compares and how much a number may move.

- :mod:`.same_inputs`: a baseline and a run made from the same clip, dance, robot, seed and
  options (their ``made_from``), and the versions they were made with;
- :mod:`.spread`: the range each measure takes when the inputs are perturbed at the scale of
  round-off (``dancebench baseline --spread N``).
"""
