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
  help:
    app_name: lunar_exp.evaluate
    template: |-
      python -m lunar_exp.evaluate checkpoint=PATH | policy=nominal|impedance
                                   [scenario=random|tc1|tc2|tc3] [episodes=N] [key=value ...]

      Scores a policy on fixed evaluation episodes of a scenario (never the validation ones
      training chose best.pt on) and writes eval.json, eval.md and accelerations.png into
      outputs/eval/... (media=false: the JSON and Markdown only; video=true: MP4s too;
      export=true: a TorchScript actor.pt).

      Examples
        python -m lunar_exp.evaluate checkpoint=policies/residual_rollout32k.pt scenario=tc3 episodes=64
        python -m lunar_exp.evaluate policy=impedance scenario=tc3 episodes=64
        python -m lunar_exp.evaluate checkpoint=CKPT video=true compare=nominal

      Config groups (group=option)
      $APP_CONFIG_GROUPS
