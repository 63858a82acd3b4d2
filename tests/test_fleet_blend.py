"""``fleet.blend``: the config key reaches the fleet's MapFuser through the mission tree, a value outside [0, 1]
(NaN included) is refused naming the key, and the blend decides whose variance a source's estimate carries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.config import ConfigError, FleetConfig, load_mission_config, mission_config
from perception.fleet_fusion import FleetFusion, Observation


def _fuse_fleet_node(root):
    return next(n for n in root.iterate() if n.name == "FuseFleet")


@pytest.mark.parametrize("blend", [0.0, 0.25, 1.0])
def test_the_config_key_reaches_the_fleet_fuser_in_the_tree(tmp_path, blend):
    from app.tree_command import configured_tree

    path = tmp_path / "mission.toml"
    path.write_text(f"[fleet]\nblend = {blend}\n")
    assert load_mission_config(path).fleet.blend == blend
    assert _fuse_fleet_node(configured_tree(path, fleet=True)).ctx.fleet.fuser.blend == blend
    default = _fuse_fleet_node(configured_tree(fleet=True)).ctx.fleet.fuser.blend
    assert default == FleetConfig().blend


@pytest.mark.parametrize("bad", [1.5, -0.1, math.nan, math.inf, "half"])
def test_a_blend_outside_zero_to_one_is_refused_naming_the_key(bad):
    with pytest.raises(ConfigError) as info:
        mission_config({"fleet": {"blend": bad}})
    assert any(p.startswith("fleet.blend:") for p in info.value.problems), info.value.problems


def test_nan_from_a_toml_file_is_refused(tmp_path):
    path = tmp_path / "mission.toml"
    path.write_text("[fleet]\nblend = nan\n")
    with pytest.raises(ConfigError, match=r"fleet\.blend: must be a finite number \(got nan\)"):
        load_mission_config(path)


def test_the_blend_chooses_between_the_own_and_the_learnt_variance():
    own = np.diag([0.04, 0.09])
    obs = [Observation("a", 1.0, "depth_image", np.array([2.0, 1.0]), own, None, np.array([0.0, 0.0, 0.0]))]
    learnt = 0.01  # FleetFusion's SensorAccuracy starts every source there
    for blend in (0.0, 0.5, 1.0):
        fused = FleetFusion(blend=blend).fuse(obs, now=1.0)
        np.testing.assert_allclose(fused.cov, (1 - blend) * own + blend * learnt * np.eye(2), atol=1e-12)
