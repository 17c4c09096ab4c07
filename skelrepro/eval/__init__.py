"""The evaluation layer: test protocols, the Euler-angle metric, scoring a predictor,
forward kinematics. It knows nothing of models or training.
"""
