"""denoisers.evaluate.score: the fraction of the feature error left, on constructed images."""

from __future__ import annotations

import torch

from nighttrack.denoisers.evaluate import score, table


class _TowardsClean(torch.nn.Module):
    """Moves the input a fraction ``a`` of the way to a known constant clean image."""

    def __init__(self, clean: float, a: float):
        super().__init__()
        self.clean, self.a = clean, a

    def forward(self, x):
        return x + self.a * (self.clean - x)


def _images(n=3, clean=0.5, sigma=0.1):
    g = torch.Generator().manual_seed(0)
    c = torch.full((1, 3, 16, 16), clean)
    return [((c + sigma * torch.randn(c.shape, generator=g)).clamp(0, 1), c) for _ in range(n)]


def test_feature_left_is_the_squared_error_ratio_for_identity_features():
    images = _images()
    # with the identity as the "feature network" the distance is the summed squared error, and a
    # stage that removes half the error leaves a quarter of it
    half = score("half", _TowardsClean(0.5, 0.5), images, features=lambda x: x)
    assert abs(half.feature_left - 0.25) < 1e-6
    assert score("noisy", None, images, features=lambda x: x).feature_left == 1.0
    assert score("clean", _TowardsClean(0.5, 1.0), images, features=lambda x: x).feature_left == 0.0
    assert score("no features", None, images).feature_left is None


def test_feature_left_pools_over_images_and_lists_of_maps():
    images = _images(n=2)
    pooled = score("s", _TowardsClean(0.5, 0.5), images, features=lambda x: [x, 2 * x])
    assert abs(pooled.feature_left - 0.25) < 1e-6  # both maps scale alike
    rows = [score("noisy", None, images, features=lambda x: x), pooled, score("plain", None, images)]
    text = table(rows)
    assert "feature error left" in text.splitlines()[0] and text.splitlines()[-1].rstrip().endswith("-")
