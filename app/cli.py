"""The ``target-tracker`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from sim_fixtures.scenario import SCENARIO_DIR, ScenarioError, load_scenario, resolve_scenario_path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="target-tracker", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("sim", help="run a scenario in the simulator alone and optionally record a fixture stream")
    sim.add_argument("scenario", help="scenario file, or the name of a shipped one (see `scenario list`)")
    sim.add_argument("--record", type=Path, metavar="DIR", help="write a fixture stream to DIR")
    sim.add_argument("--max-ticks", type=int, metavar="N", help="stop after N ticks")
    sim.add_argument("--rgb-format", choices=("png", "jpeg"), default="png",
                     help="RGB images in the recording: png (lossless, default) or jpeg (smaller)")
    sim.add_argument("--report", type=Path, metavar="FILE", help="write the run summary as JSON")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")

    run = sub.add_parser("run", help="run the mission on a scenario (simulated) or a recorded fixture stream")
    run.add_argument("scenario", help="scenario file or shipped name, or a recording directory")
    run.add_argument("--config", type=Path, metavar="FILE", help="mission config TOML (over the scenario's [mission])")
    run.add_argument("--headless", action="store_true", help="no viewer (the default: nothing is shown)")
    run.add_argument("--max-ticks", type=int, metavar="N")
    run.add_argument("--trace", type=Path, metavar="FILE.jsonl", help="one JSON line per robot per tick")
    run.add_argument("--report", type=Path, metavar="FILE.json")
    run.add_argument("--realtime", action="store_true", help="tick at the configured rate instead of flat out")
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    tree = sub.add_parser("tree", help="print the mission tree as configured")
    tree.add_argument("--format", choices=("unicode", "ascii", "dot"), default="unicode")
    tree.add_argument("--config", type=Path, metavar="FILE")

    sc = sub.add_parser("scenario", help="list and validate scenario files")
    sc_sub = sc.add_subparsers(dest="action", required=True, metavar="ACTION")
    val = sc_sub.add_parser("validate", help="check scenario files; one line per problem, exit status 2 if any")
    val.add_argument("files", nargs="+", help="scenario files or shipped scenario names")
    sc_sub.add_parser("list", help="list the shipped scenarios")

    ds = sub.add_parser("dataset", help="render a synthetic detection dataset in the YOLO layout")
    ds.add_argument("--out", type=Path, required=True, metavar="DIR")
    ds.add_argument("--n", type=int, required=True, metavar="N", help="number of images")
    ds.add_argument("--seed", type=int, default=0, metavar="S")
    ds.add_argument("--modality", choices=("rgb", "thermal"), default="rgb",
                    help="rgb: person and robot from the stereo camera; thermal: person from perspective and ring "
                         "thermal cameras")
    ds.add_argument("--split", default="0.8,0.1,0.1", metavar="TRAIN,VAL,TEST",
                    help="fractions for the train, val and test splits (default 0.8,0.1,0.1)")
    ds.add_argument("--quiet", action="store_true", help="no progress bar")

    # the train command's own parser is built when it runs, so no other command imports torch
    tr = sub.add_parser("train", add_help=False,
                        help="train the YOLO-style detector and export ONNX (needs the train extra)")
    tr.add_argument("train_args", nargs=argparse.REMAINDER)

    det = sub.add_parser("detector", help="evaluate detectors")
    det_sub = det.add_subparsers(dest="action", required=True, metavar="ACTION")
    ev = det_sub.add_parser("eval", help="mAP, precision, recall and latency on one split of a dataset")
    from app.detector_eval import add_arguments as add_eval_arguments

    add_eval_arguments(ev)

    exp = sub.add_parser("experiment", help="reproduce a paper's experiment in simulation")
    exp_sub = exp.add_subparsers(dest="action", required=True, metavar="EXPERIMENT")
    tmf = exp_sub.add_parser("tmf", help="TMF Tables IV, V and VII: stereo IR, O-D fusion, average, MAP, occlusion")
    from app.experiment_tmf import add_arguments as add_tmf_arguments

    add_tmf_arguments(tmf)

    rec = sub.add_parser("recording", help="inspect and verify recorded fixture streams")
    rec_sub = rec.add_subparsers(dest="action", required=True, metavar="ACTION")
    info = rec_sub.add_parser("info", help="summarise a recording without decoding images")
    info.add_argument("dir", type=Path)
    ver = rec_sub.add_parser("verify", help="read every frame; report the first broken one")
    ver.add_argument("dir", type=Path)
    return p


def _validate(files: Sequence[str]) -> int:
    from sim_fixtures.validate import problems_in_file

    bad = 0
    for f in files:
        try:
            path = resolve_scenario_path(f)
        except ScenarioError as exc:
            print(exc.problems[0])
            bad += 1
            continue
        found = problems_in_file(path)
        if found:
            bad += 1
            for line in found:
                print(f"{path}: {line}")
        else:
            print(f"{path}: ok")
    return 2 if bad else 0


def _scenario_list() -> int:
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        try:
            s = load_scenario(path)
            print(f"{s.name:18s} {s.duration_s:6.1f} s  robots: {', '.join(r.name for r in s.robots):20s} "
                  f"{s.description}")
        except ScenarioError as exc:
            print(f"{path.stem:18s} INVALID: {exc}")
    return 0


def _sim(args: argparse.Namespace) -> int:
    from app.sim_command import run_sim

    scenario = load_scenario(args.scenario)
    if args.max_ticks is not None and args.max_ticks < 1:
        print("--max-ticks must be at least 1", file=sys.stderr)
        return 2
    out = run_sim(scenario, record=args.record, max_ticks=args.max_ticks, rgb_format=args.rgb_format,
                  report=args.report, progress=not args.quiet)
    print(f"{out['scenario']}: {out['ticks']} ticks ({out['sim_time_s']:.1f} s simulated) in {out['wall_s']:.1f} s; "
          f"tick {out['tick_ms_median']:.1f} ms median ({out['realtime_factor']:.1f}x real time)")
    for name, r in out["robots"].items():
        print(f"  {name}: collisions on {r['collision_ticks']} ticks, odometry drift {r['odometry_drift_m']:.3f} m, "
              f"{r['marker_fixes']} marker fixes, target visible {json.dumps(r['target_visible_share'])}")
    if args.record:
        print(f"  recording: {args.record}")
    if args.report:
        print(f"  report: {args.report}")
    return 0


def _recording(args: argparse.Namespace) -> int:
    from sim_fixtures.recording import RecordingError, open_stream, summarise

    if args.action == "info":
        print(json.dumps(summarise(args.dir), indent=2))
        return 0
    try:
        src = open_stream(args.dir, strict=False)
    except RecordingError as exc:
        print(exc, file=sys.stderr)
        return 1
    n = sum(1 for _ in src)
    if src.errors:
        print(f"{n} good ticks, then: {src.errors[0]}")
        return 1
    print(f"{args.dir}: {n} ticks, all intact{'' if src.complete else ' (recording was not closed: incomplete)'}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from app.config import ConfigError, load_mission_config
    from app.mission import run_mission
    from perception.detectors.base import DetectorError
    from sim_fixtures.recording import RecordingError, open_stream

    source = cameras = None
    target = Path(args.scenario)
    try:
        if target.is_dir():
            stream = open_stream(target)
            from sim_fixtures.scenario import scenario_from_dict

            scenario = scenario_from_dict(stream.scenario_raw, str(target))
            source, cameras = iter(stream), stream.cameras
        else:
            scenario = load_scenario(args.scenario)
        config = load_mission_config(args.config, scenario.mission)
        out = run_mission(scenario, config, max_ticks=args.max_ticks, trace=args.trace, report=args.report,
                          progress=not args.quiet, realtime=args.realtime, source=source, cameras=cameras)
    except (ConfigError, DetectorError, RecordingError) as exc:
        for line in getattr(exc, "problems", [str(exc)]):
            print(f"{getattr(exc, 'source', 'error')}: {line}" if hasattr(exc, "problems") else line,
                  file=sys.stderr)
        return 2
    rmse = out["rmse_m"]
    print(f"{out['scenario']}: {out['ticks']} ticks, RMSE {'n/a' if rmse is None else f'{rmse:.3f} m'} "
          f"(paper: about 0.1 m), estimate on {100 * out['estimate_coverage']:.1f}% of ticks, "
          f"{out['reacquisitions']} reacquisitions {out['reacquisition_delays_s']}, {out['collisions']} collisions, "
          f"loop {out['loop_hz']:.0f} Hz")
    for path in (args.trace, args.report):
        if path:
            print(f"  wrote {path}")
    return 0


def _tree(args: argparse.Namespace) -> int:
    import py_trees

    from app.config import load_mission_config
    from app.mission import build_context, make_robot_run
    from perception.cameras import PinholeCamera

    config = load_mission_config(args.config)
    camera = PinholeCamera.from_hfov(640, 480, 90.0).info(config.camera, (0.05, 0.03, 0.4), 0.0, "rgb", True)

    class _NoDetector:  # printing the tree needs no model
        names = ("person", "robot")

        def detect(self, image):
            return []

    run = make_robot_run(build_context("robot", camera, config, "person", (0.0, 0.0, 0.0), _NoDetector()))
    root = run.tree.root
    if args.format == "dot":
        print(py_trees.display.dot_tree(root).to_string())
    elif args.format == "ascii":
        print(py_trees.display.ascii_tree(root))
    else:
        print(py_trees.display.unicode_tree(root))
    return 0


def _dataset(args: argparse.Namespace) -> int:
    from sim_fixtures.dataset import DatasetSpec, generate, parse_split

    try:
        spec = DatasetSpec(args.out, args.n, args.seed, args.modality, parse_split(args.split))
        meta = generate(spec, progress=not args.quiet)
    except ValueError as exc:
        print(f"dataset: {exc}", file=sys.stderr)
        return 2
    for split, c in meta["counts"].items():
        if c["images"]:
            boxes = ", ".join(f"{k} {v}" for k, v in c["boxes"].items())
            print(f"  {split:5s}: {c['images']} images ({c['empty']} without objects), boxes: {boxes}")
    print(f"wrote {args.out}/data.yaml")
    return 0


def _train(train_args: list[str]) -> int:
    try:
        from models.training.train import add_arguments
        from models.training.train import main as train_main
    except ImportError as exc:
        print(f"train needs the train extra (PyTorch): pip install -e '.[train]' ({exc})", file=sys.stderr)
        return 2
    parser = argparse.ArgumentParser(prog="target-tracker train",
                                     description="Train the YOLO-style detector on a YOLO-layout dataset and export "
                                                 "ONNX with its metadata.")
    add_arguments(parser)
    return train_main(parser.parse_args(train_args))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:  # its options belong to the trainer's own parser (see _train)
        return _train(argv[1:])
    args = _parser().parse_args(argv)
    try:
        if args.command == "scenario":
            return _validate(args.files) if args.action == "validate" else _scenario_list()
        if args.command == "sim":
            return _sim(args)
        if args.command == "recording":
            return _recording(args)
        if args.command == "run":
            return _run(args)
        if args.command == "tree":
            return _tree(args)
        if args.command == "experiment":
            from app.experiment_tmf import run as run_tmf

            return run_tmf(args)
        if args.command == "dataset":
            return _dataset(args)
        if args.command == "detector":
            from app.detector_eval import run as run_eval

            return run_eval(args)
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"{exc.source}: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
