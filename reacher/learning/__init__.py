"""What learns and what is measured: networks, replay, exploration noise, checkpoints, the DDPG
variants (algorithms/), training, evaluation, the reference policies, the inverse model of 6.1 and
the Stable-Baselines3 check."""
