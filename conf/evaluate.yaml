# python -m lunar_exp.evaluate checkpoint=PATH | policy=nominal|impedance  [scenario=tc3] [episodes=N]
#   [video=true [compare=nominal|impedance|PATH]]  (video settings: conf/video)
defaults:
  - config
  - _self_

policy: checkpoint            # checkpoint | nominal (zero residual: the nominal PD posture) |
                              # impedance (the classical baseline, conf/controller)
checkpoint: null
episodes: 32
export: false                 # also write the actor as TorchScript (actor.pt)
media: true                   # episode 0 re-run for its accelerations PNG (and with video=true the
                              # videos); false: eval.json and eval.md only (sweeps, studies)
compare: null                 # with video=true: nominal, impedance or a second checkpoint, beside the
                              # policy on the same episodes
hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${scenario.name}_${policy}
