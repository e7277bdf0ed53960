"""Where each episode's scene seed comes from, the same way for the single and the vector
environments: ``reset(seed=S)`` throws at scene S (the scene of ``safethrow episode --seed S``)
and seeds a generator from S; later resets draw their scene seeds from that generator."""
import numpy as np
from gymnasium.utils import seeding

SCENE_SEED_END = 2**63 - 1


def draw(rng: np.random.Generator) -> int:
    return int(rng.integers(0, SCENE_SEED_END))


class SceneSeeds:
    """One environment's scene-seed stream (a vector environment keeps one per sub-environment)."""

    def __init__(self):
        self.rng: np.random.Generator | None = None

    def reset(self, seed: int | None) -> int:
        if seed is not None:
            self.rng, _ = seeding.np_random(seed)
            return int(seed)
        return self.next()

    def next(self) -> int:
        if self.rng is None:
            self.rng, _ = seeding.np_random(None)
        return draw(self.rng)
