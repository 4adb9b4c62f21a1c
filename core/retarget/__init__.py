"""Retargeting: NAO joint angles from key-poses (eqs. 6-15, :mod:`.analytic`), joint limits
(:mod:`.limits`), the similarity measure (eq. 16, :mod:`.similarity`), the beat-synchronous
trajectory (sec. 3.3, :mod:`.trajectory`) and its engine-free balance
(:mod:`.kinematic_balance`)."""
