"""The ``target-tracker`` command line."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from app.cli_args import output_problems, positive_int
from sim_fixtures.scenario import SCENARIO_DIR, ScenarioError, load_scenario, resolve_scenario_path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="target-tracker", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("sim", help="run a scenario in the simulator alone and optionally record a fixture stream")
    sim.add_argument("scenario", help="scenario file, or the name of a shipped one (see `scenario list`)")
    sim.add_argument("--record", type=Path, metavar="DIR", help="write a fixture stream to DIR")
    sim.add_argument("--max-ticks", type=positive_int, metavar="N", help="stop after N ticks")
    sim.add_argument("--rgb-format", choices=("png", "jpeg"), default="png",
                     help="RGB images in the recording: png (lossless, default) or jpeg (smaller)")
    sim.add_argument("--report", type=Path, metavar="FILE", help="write the run summary as JSON")
    sim.add_argument("--overwrite", action="store_true", help="replace an existing recording at --record DIR")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")

    run = sub.add_parser("run", help="run the mission on a scenario (simulated) or a recorded fixture stream")
    run.add_argument("scenario", nargs="?", help="scenario file or shipped name, or a recording directory")
    run.add_argument("--config", type=Path, metavar="FILE", help="mission config TOML (over the scenario's [mission])")
    run.add_argument("--headless", action="store_true", help="no viewer (the default: nothing is shown)")
    run.add_argument("--max-ticks", type=positive_int, metavar="N",
                     help="stop after N ticks (at most the scenario's duration)")
    run.add_argument("--trace", type=Path, metavar="FILE.jsonl", help="one JSON line per robot per tick")
    run.add_argument("--report", type=Path, metavar="FILE.json")
    run.add_argument("--realtime", action="store_true", help="tick at the configured rate instead of flat out")
    run.add_argument("--robot", action="append", metavar="NAME",
                     help="run only this robot's tree (repeatable): one robot per process with --transport zenoh")
    run.add_argument("--transport", choices=("inprocess", "zenoh"),
                     help="fleet transport (default: the config's fleet.transport; zenoh implies --realtime)")
    run.add_argument("--listen", action="append", metavar="ENDPOINT", help="zenoh: listen on, e.g. tcp/0.0.0.0:7447")
    run.add_argument("--peer", action="append", metavar="ENDPOINT", help="zenoh: a peer's endpoint (repeatable)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    from app.rig_command import add_arguments as add_rig_arguments
    from app.rig_command import add_run_arguments as add_rig_run_arguments

    add_rig_run_arguments(run)
    add_rig_arguments(sub.add_parser("rig", help="check rig files (a real robot's cameras, drive and mission)"))
    from app.record_options import add_arguments as add_record_arguments

    add_record_arguments(run)

    tree = sub.add_parser("tree", help="show the mission tree as configured: text, graphviz dot, svg or png")
    from app.tree_command import add_arguments as add_tree_arguments

    add_tree_arguments(tree)
    from app.plot_command import add_arguments as add_plot_arguments
    from app.replay_command import add_arguments as add_replay_arguments

    add_replay_arguments(sub.add_parser("replay", help="tell a run from its trace, tick by tick (--tree: the tree)"))
    add_plot_arguments(sub.add_parser("plot", help="draw a run from its trace: top view, error and mode over time"))

    sc = sub.add_parser("scenario", help="list and validate scenario files")
    sc_sub = sc.add_subparsers(dest="action", required=True, metavar="ACTION")
    val = sc_sub.add_parser("validate", help="check scenario files; one line per problem, exit status 2 if any")
    val.add_argument("files", nargs="+", help="scenario files or shipped scenario names")
    sc_sub.add_parser("list", help="list the shipped scenarios")
    gen = sc_sub.add_parser("generate", help="write N valid scenario files of a generated family (issue 21)")
    from sim_fixtures.scenario_families import FAMILIES

    gen.add_argument("--family", required=True, choices=FAMILIES)
    gen.add_argument("--n", type=int, required=True, metavar="N")
    gen.add_argument("--seed", type=int, required=True, metavar="S")
    gen.add_argument("--out", type=Path, required=True, metavar="DIR")
    from app.evaluate_command import add_arguments as add_evaluate_arguments

    add_evaluate_arguments(sub.add_parser("evaluate", help="run the mission on many scenarios; metrics per family "
                                                           "against the goals"))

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
    # the research experiments live outside the product (experiments/); the parser imports only their options
    from experiments.tmf.cli import add_arguments as add_tmf_arguments

    add_tmf_arguments(tmf)

    from app.map_command import add_arguments as add_map_arguments

    add_map_arguments(sub.add_parser("map", help="drive a mapping robot through a scenario and write its rich 2-D map"))
    from app.calibrate_command import add_arguments as add_calibrate_arguments

    add_calibrate_arguments(sub.add_parser("calibrate", help="thermal camera (intrinsics, stereo, omni) and "
                                                             "camera-to-laser calibration from heated-board views"))
    from app.stereo_depth_command import add_arguments as add_stereo_depth_arguments

    add_stereo_depth_arguments(sub.add_parser("stereo-depth", help="depth map of one calibrated stereo pair (SGBM)"))
    from app.detect_command import add_arguments as add_detect_arguments

    add_detect_arguments(sub.add_parser("detect", help="run a detector alone on an image, a folder or a video"))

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


def _generate(args: argparse.Namespace) -> int:
    from sim_fixtures.scenario_families import write

    paths = write(args.family, args.n, args.seed, args.out)
    print(f"wrote {len(paths)} {args.family} scenarios (seed {args.seed}) to {args.out}")
    return 0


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
    problems = output_problems(report=args.report)
    if args.record is not None and args.record.exists() and not args.record.is_dir():
        problems.append(f"--record {args.record}: is a file; a recording is a folder")
    elif args.record is not None and any((args.record / n).exists() for n in ("manifest.json", "frames.jsonl")) \
            and not args.overwrite:
        problems.append(f"--record {args.record}: already holds a recording; give --overwrite to replace it")
    if _refuse(problems):
        return 2
    out = run_sim(scenario, record=args.record, max_ticks=args.max_ticks, rgb_format=args.rgb_format,
                  report=args.report, progress=not args.quiet, overwrite=args.overwrite)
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
    """``run``, with SIGTERM stopping it as Ctrl-C does from the start: an interruption before the first tick
    still leaves a report (0 ticks, marked interrupted) and a trace (empty) where they were asked for."""
    from app.mission_loop import Terminated, sigterm_stops_the_loop

    with sigterm_stops_the_loop():
        try:
            return _run_mission_command(args)
        except (KeyboardInterrupt, Terminated) as exc:
            if getattr(exc, "report", None) is None:
                exc.report = _nothing_ran(args, "terminated" if isinstance(exc, Terminated) else "interrupted")
            raise


def _nothing_ran(args: argparse.Namespace, ended: str) -> dict:
    out = {"scenario": str(args.scenario or args.rig), "ticks": 0, "ended": ended, "interrupted": True,
           "robots": {}}
    from app import strict_json

    if args.trace and not args.trace.exists():
        args.trace.write_text("")
    if args.report:
        args.report.write_text(strict_json.dumps(out, indent=2) + "\n")
    return out


def _run_mission_command(args: argparse.Namespace) -> int:
    from app.config import ConfigError, load_mission_config
    from app.mission import run_mission
    from app.record_options import RecorderError, observers
    from app.transport import TransportError
    from perception.detectors.base import DetectorError
    from sim_fixtures.recording import RecordingError, open_stream

    if _refuse(output_problems(trace=args.trace, report=args.report, record=args.record)):
        return 2
    if args.rig is not None or args.scenario is None:
        from app.rig_command import run_rig

        if args.rig is None:
            print("run: give a SCENARIO (or a recording directory) or --rig FILE", file=sys.stderr)
            return 2
        got = run_rig(args)
        if isinstance(got, int):
            return got
        _print_run(got)
        for path in (args.trace, args.report, args.record):
            if path:
                print(f"  wrote {path}")
        return 0
    source = cameras = None
    target = Path(args.scenario)
    try:
        if target.is_dir():
            stream = open_stream(target)
            from sim_fixtures.scenario import scenario_from_dict

            scenario = dataclasses.replace(scenario_from_dict(stream.scenario_raw, str(target)), source=str(target))
            source, cameras = iter(stream), stream.cameras
        else:
            scenario = load_scenario(args.scenario)
            if args.max_ticks is not None and args.max_ticks > scenario.n_ticks:
                print(f"note: --max-ticks {args.max_ticks} is past {scenario.name}'s {scenario.duration_s:g} s "
                      f"({scenario.n_ticks} ticks): the run stops there", file=sys.stderr)
        config = load_mission_config(args.config, scenario.mission)
        transport_factory = _fleet_transport(args, config)
        out = run_mission(scenario, config, max_ticks=args.max_ticks, trace=args.trace, report=args.report,
                          progress=not args.quiet, realtime=args.realtime or transport_factory is not None,
                          source=source, cameras=cameras, robots=args.robot, transport_factory=transport_factory,
                          observers=observers(args))
    except (ConfigError, DetectorError, RecordingError, TransportError, RecorderError) as exc:
        for line in getattr(exc, "problems", [str(exc)]):
            print(f"{getattr(exc, 'source', 'error')}: {line}" if hasattr(exc, "problems") else line,
                  file=sys.stderr)
        return 2
    _print_run(out)
    for path in (args.trace, args.report, args.record):
        if path:
            print(f"  wrote {path}")
    return 0


def _print_interrupted(args: argparse.Namespace, exc: BaseException, how: str) -> None:
    """The summary of the ticks that ran (the mission loop hands its report over on the exception), then how the
    run ended; the trace, report and recording were closed before."""
    report = getattr(exc, "report", None)
    if isinstance(report, dict) and report.get("robots"):
        _print_run(report)
        for path in (getattr(args, "trace", None), getattr(args, "report", None), getattr(args, "record", None)):
            if path:
                print(f"  wrote {path}")
    print(f"{how} after {report['ticks']} ticks" if isinstance(report, dict) and "ticks" in report else how,
          file=sys.stderr)


def _refuse(problems: list[str]) -> bool:
    for line in problems:
        print(line, file=sys.stderr)
    return bool(problems)


def _print_run(out: dict) -> None:
    robots = out["robots"]
    for name, r in robots.items():
        rmse = r.get("rmse_m")
        who = out["scenario"] if len(robots) == 1 else f"{out['scenario']} / {name}"
        truth = "" if "rmse_m" not in r else (
            f"RMSE {'n/a' if rmse is None else f'{rmse:.3f} m'} (paper: about 0.1 m), ")
        after = "" if "collisions" not in r else f" {r['reacquisition_delays_s']}, {r['collisions']} collisions"
        loop = "n/a" if r["loop_hz"] is None else f"{r['loop_hz']:.0f} Hz"
        print(f"{who}: {r['ticks']} ticks, {truth}estimate on {100 * r['estimate_coverage']:.1f}% of ticks, "
              f"{r['reacquisitions']} reacquisitions{after}, loop {loop}")
        fleet = r.get("fleet")
        if fleet:
            nees, f_rmse = fleet.get("nees"), fleet.get("rmse_m")
            honesty = "n/a" if nees is None else (f"{nees['mean']:.2f} (95% band {nees['band95'][0]:.2f}-"
                                                  f"{nees['band95'][1]:.2f} for an honest covariance)")
            print(f"  fleet: fused RMSE {'n/a' if f_rmse is None else f'{f_rmse:.3f} m'} on "
                  f"{100 * fleet['coverage']:.0f}% of ticks, NEES {honesty}, following the fleet "
                  f"{fleet['following_fleet_s']:.1f} s, assignment {fleet['final_assignment']}")


def _fleet_transport(args: argparse.Namespace, config):
    """``run_mission``'s transport factory for ``--transport zenoh`` (None: the default in-process bus)."""
    from app.transport.registry import create_transport

    fc = config.fleet
    name = args.transport or fc.transport
    if name != "zenoh":
        return None
    listen, connect = tuple(args.listen or fc.listen), tuple(args.peer or fc.connect)

    def factory(robot: str, clock):
        tls = {k: getattr(fc, k) or None for k in ("tls_root_ca", "tls_cert", "tls_key")}
        names = {"peer_names": tuple(fc.tls_peer_names)} if fc.tls_peer_names else {}
        return create_transport("zenoh", robot=robot, listen=listen, connect=connect, lease_s=fc.lease_s,
                                **{k: v for k, v in tls.items() if v}, **names)

    return factory


def _tree(args: argparse.Namespace) -> int:
    from app.tree_command import run as run_tree  # text, dot, svg and png views of the tree

    return run_tree(args)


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
            if args.action == "generate":
                return _generate(args)
            return _validate(args.files) if args.action == "validate" else _scenario_list()
        if args.command == "evaluate":
            from app.evaluate_command import run as run_evaluate

            return run_evaluate(args)
        if args.command == "sim":
            return _sim(args)
        if args.command == "recording":
            return _recording(args)
        if args.command == "run":
            return _run(args)
        if args.command == "rig":
            from app.rig_command import run as run_rig_command

            return run_rig_command(args)
        if args.command == "tree":
            return _tree(args)
        if args.command in ("replay", "plot"):
            from app import plot_command, replay_command

            return (replay_command if args.command == "replay" else plot_command).run(args)
        if args.command == "experiment":
            from experiments.tmf.cli import run as run_tmf

            return run_tmf(args)
        if args.command == "map":
            from app.map_command import run as run_map

            return run_map(args)
        if args.command == "calibrate":
            from app.calibrate_command import run as run_calibrate

            return run_calibrate(args)
        if args.command == "stereo-depth":
            from app.stereo_depth_command import run as run_stereo_depth

            return run_stereo_depth(args)
        if args.command == "detect":
            from app.detect_command import run as run_detect

            return run_detect(args)
        if args.command == "dataset":
            return _dataset(args)
        if args.command == "detector":
            from app.detector_eval import run as run_eval

            return run_eval(args)
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"{exc.source}: {line}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output went to a reader that closed (`| head`): nothing more to say to it
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the interpreter's own flush at exit goes there
        return 0
    except KeyboardInterrupt as exc:
        _print_interrupted(args, exc, "interrupted")
        return 130
    except BaseException as exc:  # SIGTERM during a mission: robots stopped, trace and report written
        from app.mission_loop import Terminated

        if not isinstance(exc, Terminated):
            raise
        _print_interrupted(args, exc, "terminated")
        return 143
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
