# @package reference
# Standing still at Cassie's 'home' pose: feet under the hips, F_ref = half the weight per
# foot, phi = 1 (both feet in stance). For controller diagnostics and quick tests; the
# walking library is reference=default.
name: standing
