"""The map-agnostic map model: generated training maps, raster, training, checkpoint range, sampler."""
from pathlib import Path

import numpy as np
import pytest
import torch

from lego_core.data.map_families import DEFAULT_RANGES, FAMILIES, generated_world
from lego_core.domains import map_generators as mg
from lego_core.model.checkpoint import CheckpointError, checkpoint_format
from lego_core.model.map_checkpoint import FORMAT, load_map_model, model_range, save_map_model, widen_range
from lego_core.model.map_fcn import MapFCNConfig
from lego_core.model.map_raster import CHANNELS, QUERY_FEATURES, query_features, rasterize
from lego_core.model.map_train import (MapProblem, evaluate, target_distribution, train_map_model,
                                       world_material)
from lego_core.problem import Problem
from lego_core.samplers.map_learned import MapLearnedSampler
from lego_core.samplers.registry import FALLBACK_LABEL, SamplerOptions, choose_sampler

ROOT = Path(__file__).resolve().parents[2]
CONFIG = MapFCNConfig(channels=6, dilations=(1, 2), epochs=4, patience=4, learning_rate=5e-3)


def test_generated_worlds_are_seeded_cover_the_families_and_stay_in_range():
    a, ra = generated_world(11, 3)
    b, rb = generated_world(11, 3)
    assert np.array_equal(a.data, b.data) and ra == rb and a.resolution == b.resolution
    assert not np.array_equal(generated_world(12, 3)[0].data, a.data)
    seen = set()
    for i in range(12):
        gm, r = generated_world(100 + i, i)
        seen.add(gm.params["family"])
        lo, hi = DEFAULT_RANGES["resolution"]
        assert lo - 1e-12 <= gm.resolution <= hi + 1e-12
        assert DEFAULT_RANGES["robot_radius"][0] <= r <= DEFAULT_RANGES["robot_radius"][1]
        assert max(gm.data.shape) <= DEFAULT_RANGES["max_side_cells"] + 1
        assert (~gm.domain(robot_radius=r).grid.blocked).any()  # the robot fits somewhere
    assert seen == set(FAMILIES)


def _doors_world(seed: int, size: int = 60, resolution: float = 0.05, radius: float = 0.15):
    """A room grid and problems whose targets sit in its doors (a stand-in for LEGO's bottlenecks)."""
    wall = 2
    gm = mg.room_grid(size, rooms=4, wall=wall, door=int(np.ceil(2 * radius / resolution)) + 3, seed=seed,
                      resolution=resolution, extra_doors=1.0)
    domain = gm.domain(robot_radius=radius)
    mw = world_material(domain, CONFIG)
    free = ~domain.grid.blocked
    m = int(np.linspace(0, size - wall, 3).round()[1])  # the inner wall lines of the 2 x 2 rooms
    door = np.zeros_like(free)
    door[m:m + wall, :] = door[:, m:m + wall] = True
    door &= free
    targets = domain.grid.cell_centers(*np.nonzero(door))
    assert len(targets) > 0
    rng = np.random.default_rng(seed)
    cells = np.argwhere(free)
    for _ in range(6):
        s, g = (domain.grid.cell_centers(*cells[i]) for i in rng.integers(len(cells), size=2))
        idx, w = target_distribution(mw.raster, targets[rng.permutation(len(targets))[:6]], True)
        mw.problems.append(MapProblem(s, g, idx, w))
    return domain, mw


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    torch.manual_seed(0)
    _, mw = _doors_world(1)
    result = train_map_model([mw], [], CONFIG)
    path = tmp_path_factory.mktemp("mapmodel") / "maps.pt"
    save_map_model(path, result.network, model_range=model_range([0.04, 0.06], [0.1, 0.3]),
                   dataset={"path": "synthetic", "scheme": "lego", "domain": "genmap"},
                   training={"best_val_loss": result.best_val_loss})
    return path, result


def test_raster_blocks_are_exact_unions_of_map_cells():
    gm = mg.cave(77, seed=3, resolution=0.05)
    d = gm.domain(robot_radius=0.2)
    r = rasterize(d, 0.5)
    assert r.block == 2 and r.inputs.shape == (len(CHANNELS), 39, 39)
    assert np.allclose(r.inputs[3], 2 * 0.05 / 0.2)
    assert np.isclose(r.inputs[0].sum() * 4, (~d.grid.blocked).sum())  # free fractions add up to the free cells
    pts = r.draw_in_blocks(np.arange(len(r.candidates)), np.random.default_rng(0))
    assert d.is_valid(pts).all() and np.array_equal(r.blocks_of(pts), r.candidates)


def test_training_lowers_the_loss_below_uniform(trained):
    _, result = trained
    assert result.history[-1]["train_loss"] < result.history[1]["train_loss"]
    assert result.best_val_loss < result.val_uniform_loss  # better than free-area-uniform on the doors


def test_checkpoint_records_range_and_provenance_and_loads_weights_only(trained, tmp_path):
    path, result = trained
    assert checkpoint_format(path) == FORMAT
    model = load_map_model(path)
    assert model.range["resolution"] == [0.04, 0.06] and model.range["robot_radius"] == [0.1, 0.3]
    assert model.range["frame"]["origin_yaw"] == 0.0 and model.range["domain"] == "occupancy"
    assert model.dataset["scheme"] == "lego" and model.training["best_val_loss"] == result.best_val_loss
    payload = torch.load(path, weights_only=True)
    assert payload["channels"] == list(CHANNELS) and payload["query_features"] == list(QUERY_FEATURES)
    torch.save({"format": FORMAT, "state_dict": {}, "evil": object()}, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="weights_only"):
        load_map_model(tmp_path / "bad.pt")
    torch.save({"format": "lego-cvae/1"}, tmp_path / "cvae.pt")
    with pytest.raises(CheckpointError, match="not a map model"):
        load_map_model(tmp_path / "cvae.pt")
    assert widen_range(model.range, 0.1, 0.05)["resolution"] == [0.04, 0.1]


def test_samples_on_a_map_size_it_never_saw(trained):
    path, _ = trained
    gm = mg.office(143, corridor=6, room_depth=14, door=6, seed=4, resolution=0.05)
    d = mg.GeneratedMap(gm.data[:, :97], 0.05, (3.0, -2.0, 0.0)).domain(robot_radius=0.2)  # 143 x 97, offset
    choice = choose_sampler("lego", d, path)
    assert choice.fallback_note is None and isinstance(choice.sampler, MapLearnedSampler)
    free = np.argwhere(~d.grid.blocked)
    problem = Problem(d, d.grid.cell_centers(*free[0]), d.grid.cell_centers(*free[-1]))
    a = choice.sampler.sample(problem, 200, np.random.default_rng(5))
    b = choice.sampler.sample(problem, 200, np.random.default_rng(5))
    assert a.states.shape == (200, 2) and d.is_valid(a.states).all() and a.rejected == 0
    assert np.array_equal(a.states, b.states)  # a function of the generator
    f, p = choice.sampler.density(problem)
    assert np.isclose(p.sum(), 1.0) and p.max() > 2 * p.min()  # a density, not uniform
    # the folded per-query logits are the model's linear form in the query features
    logits = (f.coef * query_features(f.raster, problem.start, problem.goal, centres=f.centres)).sum(0)
    want = np.exp(logits - logits.max())
    assert np.allclose(p, want / want.sum(), rtol=1e-4, atol=1e-7 * want.max() / want.sum())
    spaced = choose_sampler("lego", d, path, options=SamplerOptions(min_spacing=0.3)).sampler
    spread = spaced.sample(problem, 50, np.random.default_rng(1))
    assert len(spread.states) == 50 and d.is_valid(spread.states).all()


@pytest.mark.parametrize("radius,resolution,reason", [(0.45, 0.05, "robot radius 0.45 m is outside"),
                                                      (0.2, 0.1, "map resolution 0.1 m is outside")])
def test_out_of_range_maps_fall_back_to_halton_with_the_reason(trained, radius, resolution, reason):
    path, _ = trained
    d = mg.cave(40, seed=1, resolution=resolution).domain(robot_radius=radius)
    choice = choose_sampler("lego", d, path)
    assert choice.label == FALLBACK_LABEL and reason in choice.fallback_note and "Halton" in choice.fallback_note


def test_fine_tuning_improves_the_loss_on_the_new_map(trained):
    path, _ = trained
    base = load_map_model(path)
    _, new = _doors_world(7, size=72, resolution=0.05, radius=0.2)
    before = evaluate(base.network, [new])
    tuned = train_map_model([new], [], MapFCNConfig.from_dict({**base.config.to_dict(), "epochs": 3,
                                                                "learning_rate": 2e-3}), init=base.network)
    assert evaluate(tuned.network, [new]) < before
    assert evaluate(base.network, [new]) == pytest.approx(before)  # the init model itself is untouched


def test_shipped_map_model_serves_both_nav2_maps():
    from lego_core.domains.occupancy import OccupancyGridDomain

    model = load_map_model(ROOT / "models" / "lego_maps.pt")
    assert model.dataset["domain"] == "genmap" and model.dataset["scheme"] == "lego" and model.dataset["sha256"]
    assert model.range["robot_radius"] == [0.1, 0.4] and model.range["resolution"] == [0.025, 0.1]
    for name in ("depot.yaml", "tb3_sandbox.yaml"):
        d = OccupancyGridDomain.from_map_file(ROOT / "maps" / name, robot_radius=0.2)
        choice = choose_sampler("lego", d, "models/lego_maps.pt")
        assert choice.fallback_note is None, choice.fallback_note
        free = np.argwhere(~d.grid.blocked)
        res = choice.sampler.sample(Problem(d, d.grid.cell_centers(*free[10]), d.grid.cell_centers(*free[-10])), 100,
                                    np.random.default_rng(0))
        assert len(res.states) == 100 and d.is_valid(res.states).all()
        # the maps benchmark asks every learned sampler for a cheaper decoder; this one has none
        assert choice.sampler.set_decoder_precision("bfloat16") == "float32"
        # on a map the learned nodes join within 0.5 of the radius unless the config says otherwise
        from lego_core.planner import Planner, PlannerConfig

        assert Planner(d, choice.sampler).learned_radius_scale() == 0.5
        assert Planner(d, choice.sampler, PlannerConfig(learned_radius_scale=1.0)).learned_radius_scale() == 1.0


def test_lego_train_maps_fine_tunes_from_init_and_records_provenance(trained, tmp_path):
    import json

    from lego_core.cli.train import main

    init, _ = trained
    yaml_path = mg.write_map_files(mg.room_grid(80, rooms=4, wall=2, door=12, seed=3, resolution=0.05), tmp_path / "b")
    out = tmp_path / "b_tuned.pt"
    assert main(["--maps", str(yaml_path), "--robot-radius", "0.35", "--problems", "3", "--workers", "1",
                 "--epochs", "2", "--init", str(init), "--out", str(out), "--no-progress"]) == 0
    model = load_map_model(out)
    assert model.dataset["init"]["path"] == str(init) and model.dataset["domain"] == "map"
    assert Path(model.dataset["path"]).is_file() and model.dataset["problems"] == 3
    assert model.range["robot_radius"] == [0.1, 0.35] and model.range["resolution"] == [0.04, 0.06]  # widened
    log = json.loads(out.with_suffix(".log.json").read_text())
    assert log["training"]["init_val_loss"] is not None and np.isfinite(log["training"]["init_val_loss"])
    assert log["training"]["epochs_run"] >= 1
    assert main(["--maps", str(yaml_path), "--dataset", "x.npz", "--out", str(out)]) == 2  # one source only


def test_a_map_without_free_cells_gives_no_nodes(trained):
    path, _ = trained
    d = mg.GeneratedMap(np.full((20, 30), 100, np.int8), 0.05).domain(robot_radius=0.2)
    sampler = choose_sampler("lego", d, path).sampler
    res = sampler.sample(Problem(d, np.array([0.2, 0.2]), np.array([1.2, 0.8])), 10, np.random.default_rng(0))
    assert res.states.shape == (0, 2)
