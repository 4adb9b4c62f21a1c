"""Beyond the paper: what makes the retargeted dance one NAO can perform. The joints a
refinement moves (:mod:`.variables`), eq. 16 as the objective (:mod:`.optimise`), balance
(:mod:`.balance`), self-collision repair (:mod:`.collision_repair`), both as post-steps
(:mod:`.post_steps`), and the differential-IK peer it is compared with (:mod:`.ik_peer`)."""
