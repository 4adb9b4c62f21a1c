"""The dance of a humanoid other than NAO (``--robot op3``, ``--robot g1``): the same
pipeline, read from the robot's description.

The TGA key-poses (eq. 1) are adapted to the robot's own segment lengths (eqs. 2-5,
:mod:`.adapt`). The analytic retargeting of eqs. 6-15 is NAO's kinematics and only NAO's;
every other robot's joint angles come from eq. 16 itself, minimised (:mod:`.solve`), with the
same objective as NAO's optimised retargeting (:mod:`dancebench.refine.optimise`), so their
key-poses are comparable. The key-poses are solved as the dance is danced: both feet flat
where they stand, the whole-body ZMP of every transition inside the soles (:mod:`.zmp`),
the joints inside their limits, speeds and efforts (:mod:`.effort`), and every
self-collision pair apart (:mod:`.clearance`). :mod:`.dance` plays them on the beat grid as
NAO's are (sec. 3.3).

Frames: the robot's root frame (z-up) for the robot, the TGA's body frame for the dancer;
eq. 16 compares internal distances only, so no frame is aligned. Metres, radians, seconds.
"""
