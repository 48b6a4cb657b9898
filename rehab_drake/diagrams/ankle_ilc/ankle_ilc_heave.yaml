# Paper 001, Fig. 8: a heave exercise against a patient who resists, desired force zero:
# over nine repetitions the force falls from one to the next, the offset grows and the
# phase stops less each time. Over ankle_ilc.yaml:
#   .venv/bin/rehab-drake simulate ankle-ilc --scenario rehab_drake/diagrams/ankle_ilc/ankle_ilc_heave.yaml
amplitude: [0.05, 0.0, 0.0]
dmp: {repetitions: 9}
ilc:
  threshold: [5.0, 3.0, 1.5]
