"""Script a scenario in a few lines of code, for tests and notebooks.

    sc = build_scenario(target=human([(4.0, 3.0)]), robots=[tracker((1.0, 3.0, 0.0))],
                        obstacles=[box((2.5, 2.2), (0.4, 0.4, 1.0))])
    for bundles in run_stream(sc, max_ticks=10):
        ...

Everything goes through the same validation as a TOML file, so a scripted scenario that
makes no sense is refused with the same messages.
"""

from __future__ import annotations

from typing import Any

from sim_fixtures.scenario import Scenario, scenario_from_dict


def box(center: tuple[float, float], size: tuple[float, float, float], **extra: Any) -> dict[str, Any]:
    return {"kind": "box", "center_m": list(center), "size_m": list(size), **extra}


def cylinder(center: tuple[float, float], radius: float, height: float, **extra: Any) -> dict[str, Any]:
    return {"kind": "cylinder", "center_m": list(center), "size_m": [radius, height], **extra}


def human(waypoints, speed: float = 0.4, loop: bool = True, **extra: Any) -> dict[str, Any]:
    return {"kind": "human", "waypoints_m": [list(w) for w in waypoints], "speed_mps": speed, "loop": loop, **extra}


def robot_target(waypoints, speed: float = 0.3, loop: bool = True, **extra: Any) -> dict[str, Any]:
    return {"kind": "robot", "waypoints_m": [list(w) for w in waypoints], "speed_mps": speed, "loop": loop, **extra}


def tracker(start_pose: tuple[float, float, float], name: str = "tracker", sensors: tuple[str, ...] = ("stereo",),
            **extra: Any) -> dict[str, Any]:
    return {"name": name, "start_pose": list(start_pose), "sensors": list(sensors), **extra}


def scenario_dict(*, target: dict[str, Any], robots: list[dict[str, Any]], obstacles: list[dict[str, Any]] = (),
                  bystanders: list[dict[str, Any]] = (), size_m: tuple[float, float] = (8.0, 6.0),
                  name: str = "scripted", seed: int = 0, duration_s: float = 10.0, dt_s: float = 1 / 15,
                  world: dict[str, Any] | None = None) -> dict[str, Any]:
    raw: dict[str, Any] = {
        "name": name, "seed": seed, "duration_s": duration_s, "dt_s": dt_s,
        "world": {"size_m": list(size_m), "obstacles": list(obstacles), **(world or {})},
        "target": target, "robots": list(robots),
    }
    if bystanders:
        raw["bystanders"] = list(bystanders)
    return raw


def build_scenario(**kwargs: Any) -> Scenario:
    """``scenario_dict`` validated and built; raises ScenarioError listing every problem."""
    return scenario_from_dict(scenario_dict(**kwargs), source=kwargs.get("name", "scripted"))
