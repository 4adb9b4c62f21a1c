"""The paper's representation and key-poses (sec. 3.1-3.2): TGA spheres per label and
metrical class (:mod:`.tga`), key-pose synthesis inside them (eq. 1, :mod:`.synthesis`) and
their adaptation to NAO's morphology (eqs. 2-5, :mod:`.adapt`)."""
