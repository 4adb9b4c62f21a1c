"""dancebench core pipeline: motion capture, musical meter, TGA, key-poses, retargeting.

Frames: every position in this package is in metres, in a right-handed z-up frame.
Angles are radians. Times are seconds.
"""
