# python -m lunar_exp.view checkpoint=PATH | policy=nominal|impedance  [scenario=tc3] [episode=0]
# MuJoCo's interactive viewer on one evaluation episode at a time (needs a display).
defaults:
  - config
  - _self_

policy: checkpoint            # checkpoint | nominal | impedance (conf/controller)
checkpoint: null
episode: 0                    # the evaluation episode shown first (as evaluate's episode i); N: next
slowdowns: [1, 4, 10]         # playback this many times slower than real time; Z cycles them
