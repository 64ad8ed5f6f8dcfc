"""Spring-mass reference library (paper: "References"): x_ref, F_ref, φ, gait timing, joint references.

Paper: "References" (Duan et al., ICRA 2021) — task-space references from an actuated
spring-mass model, indexed by commanded speed and gait phase. Modules:
:mod:`~tsloco.references.spring_mass` (model + CasADi/IPOPT optimizer),
:mod:`~tsloco.references.build` (sampling, swing curves, file),
:mod:`~tsloco.references.ik` (joint references), :mod:`~tsloco.references.library`
(loader, interpolation, φ), :mod:`~tsloco.references.metrics` (the ``show`` table).
"""

from tsloco.references.library import (PACKAGED, Reference, ReferenceLibrary, interpolate,
                                       interpolate_many, load_library, stance_weight)

__all__ = ["PACKAGED", "Reference", "ReferenceLibrary", "interpolate", "interpolate_many",
           "load_library", "stance_weight"]
