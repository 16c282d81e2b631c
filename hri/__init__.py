"""The course's library between the simulator and the scripts: training, evaluation,
demonstrations, intent inference, shared autonomy and DAgger.

It imports `carlo` and `utils`, never a script; the assignment's parts (a network, a loss,
a training step, a goal posterior, a robot action) reach it by argument.
"""
