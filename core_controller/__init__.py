"""Engine-agnostic whole-body operational-space controller for a passive-foot biped."""
