"""The landing MDP as pure functions of batched arrays (leading dimension = env)."""
