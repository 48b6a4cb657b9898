# Paper 001, Fig. 8: a heave exercise against a patient who resists, desired force zero:
# over nine repetitions the force falls from one to the next, the offset grows and the
# phase stops less each time. Over ankle_ilc.yaml:
#   .venv/bin/rehab-drake simulate ankle-ilc --scenario rehab_drake/diagrams/ankle_ilc/ankle_ilc_heave.yaml
# (alpha_px 0.2: with 0.5 the first repetitions, 12 N over the threshold, take 35-40 s each)
amplitude: [0.05, 0.0, 0.0]
dmp: {repetitions: 9, alpha_px: 0.2}
ilc:
  threshold: [12.0, 3.0, 1.5]
max_duration: 400.0
