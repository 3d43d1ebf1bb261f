# Runtime options (hvio-run / hvio run): the base of every shipped config. Every key has a
# built-in default (the C++ option tables); this file lists only where the shipped default
# differs. `hvio check-config --list` prints every key with its type, range, default and doc;
# docs/configuration.md says how `base:`, overlays and `--set` work.
name: default
estimator:
  min_keyframe_interval_s: 0.14  # closer front-end keyframes are folded into pre-integration (mono: 0.02, its tracks are short)
  solver_iterations: 2           # iSAM2 steps per keyframe (stereo 2; mono 1: more over-fits its short tracks)
