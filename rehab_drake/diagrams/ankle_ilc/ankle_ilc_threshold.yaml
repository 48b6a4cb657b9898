# Paper 001, Fig. 9: the reference peaks where the foot's force reaches 17.5 N and the
# therapist's threshold is 13 N (the paper's pair: 0.5 m and 0.35 m, 30 N/m; on this foot
# the heave stiffness is the knee support's 500 N/m, so 17.5 N sits 35 mm above home):
# the first repetitions pass 13 N, and within 14 a whole repetition stays under it.
amplitude: [0.035, 0.0, 0.0]
dmp: {repetitions: 14}
ilc:
  threshold: [13.0, 3.0, 1.5]
