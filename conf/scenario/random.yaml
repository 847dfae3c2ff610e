# The paper's randomization envelope (conf/randomization/paper.yaml), unchanged.
defaults:                      # absolute: the paper's envelope, whatever the training
  - /randomization/paper@envelope   # randomization is; `randomization` entries replace its
  - _self_                          # entries whole (lunar_exp.envs.factory.scenario_randomization)
name: random
description: the randomization envelope
randomization: {}
