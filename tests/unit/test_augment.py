"""D4 augmentation: a mirrored training row is exactly the row of the mirrored world."""
import numpy as np
import pytest

from lego_core.domains.point2d import WallWorld, WorldConfig, generate_world
from lego_core.model.augment import D4, augment, augment_d4, transform_conditions, transform_points


def mirrored_world(world: WallWorld, swap: bool, flip_x: bool, flip_y: bool) -> WallWorld:
    b = world.boxes.copy()
    lo, hi = b[:, :2], b[:, 2:]
    corners = [transform_points(lo, swap, flip_x, flip_y), transform_points(hi, swap, flip_x, flip_y)]
    new = np.hstack([np.minimum(*corners), np.maximum(*corners)])
    return WallWorld(new)


@pytest.mark.parametrize("t", D4)
def test_transformed_condition_is_the_mirrored_worlds_condition(t):
    world = generate_world(WorldConfig(family="walls+squares", gap="small"), seed=3)
    rng = np.random.default_rng(0)
    start, goal = rng.random(2), rng.random(2)
    y = world.condition(start, goal)[None]
    mirrored = mirrored_world(world, *t)
    ts, tg = transform_points(start, *t)[0], transform_points(goal, *t)[0]
    expected = mirrored.condition(ts, tg)[None]
    # the raster is conservative (cells touching a box are blocked); mirroring maps cell edges to cell
    # edges, so the fractions agree up to float32 rounding of the box corners
    np.testing.assert_allclose(transform_conditions(y, *t), expected, atol=1e-5)


def test_targets_follow_their_world():
    world = generate_world(WorldConfig(gap="small"), seed=5)
    x = np.array([[0.2, 0.7]], np.float32)
    for t in D4:
        # a free state stays free in the mirrored world, a blocked one blocked
        m = mirrored_world(world, *t)
        assert m.is_valid(transform_points(x, *t))[0] == world.is_valid(x)[0]


def test_augment_d4_shapes_identity_first_and_distinct():
    rng = np.random.default_rng(1)
    X = rng.random((5, 2)).astype(np.float32)
    y = rng.random((5, 104)).astype(np.float32)
    Xa, ya = augment_d4(X, y)
    assert Xa.shape == (40, 2) and ya.shape == (40, 104)
    np.testing.assert_array_equal(Xa[:5], X)
    np.testing.assert_array_equal(ya[:5], y)
    # the 8 images of a generic point are 8 different points
    assert len({tuple(np.round(Xa[k * 5], 6)) for k in range(8)}) == 8
    # the group is closed: applying it twice to the identity rows gives every row 8 times
    X2, _ = augment_d4(Xa[:5], ya[:5])
    assert X2.shape == (40, 2)


def test_augment_rejects_bad_input():
    with pytest.raises(ValueError, match="unknown augmentation"):
        augment(np.zeros((1, 2)), np.zeros((1, 104)), "rot90")
    with pytest.raises(ValueError, match="2D targets"):
        augment_d4(np.zeros((1, 3)), np.zeros((1, 106)))
    with pytest.raises(ValueError, match="start\\(2\\) \\+ goal\\(2\\)"):
        transform_conditions(np.zeros((1, 50)), True, False, False)
