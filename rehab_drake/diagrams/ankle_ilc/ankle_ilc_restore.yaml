# Range restoring (paper 001, end of section 5.2.1): the Fig. 9 exercise; once the patient
# has held the adapted exercise for 2 repetitions, a quarter of the offset is removed, and
# again after each 2 more, until it is gone or the force passes the threshold again.
amplitude: [0.035, 0.0, 0.0]
dmp: {repetitions: 24}
ilc:
  threshold: [13.0, 3.0, 1.5]
  hold_repetitions: 2
  restore_steps: 4
