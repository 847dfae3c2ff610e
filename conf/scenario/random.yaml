# The training randomization envelope (conf/randomization), unchanged.
name: random
description: the randomization envelope
randomization: {}
