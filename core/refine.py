"""Placeholder until the remesher lands."""


class Remesher:
    def __init__(self, feature_size):
        self.feature_size = feature_size

    def __call__(self, session, moved):
        return 0, 0, 0.0, 0.0
