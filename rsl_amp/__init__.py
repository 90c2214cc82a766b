"""AMP on rsl-rl: the learner side of pointing-amp. It imports neither ``motions`` nor
``pointing_task``; expert samples reach it through the interface the environment offers."""
