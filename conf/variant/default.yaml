# @package _global_
# No variant: the default action, observation and randomization. The variants beside this
# file each change one of those and nothing else (the reward stays whatever reward= says).
