# Paper 001, Figs. 14-15 (section 5.2.3): the emergency button held during t in [19, 24] s
# and [44, 53] s of a heave-and-dorsiflexion exercise: the platform travels smoothly to rest
# (heave 0.3 m, roll = pitch = 0) and back, and the exercise goes on from where it stopped.
amplitude: [0.03, 0.0, 0.2]
repetition_time: 10.0
dmp: {repetitions: 5}
button_presses:
- {start: 19.0, end: 24.0}
- {start: 44.0, end: 53.0}
