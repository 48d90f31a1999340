"""``dualtip check --rig NAME``: the conformance and bring-up checks of one rig adapter.

Builds the adapter's setup as ``dualtip run`` would (rig.yaml, the simulation file and a
scene from ``--protocol``, or ``config/rig.yaml`` and ``config/sim.yaml`` in the working
directory with a one-sphere scene), runs ``dualtip.supervisor.testing.run_checks``, prints
one row per check, closes the devices. Exit 0 when every check passed (or had nothing to
verify), 1 when one failed, 2 on bad input (an unknown adapter, a missing vendor library).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dualtip.supervisor.cli.main import EXIT_FAILED, EXIT_OK, command, plugin_options
from dualtip.supervisor.inputs.yaml_lines import InputError

__all__ = ["check_command"]

CONFIG, SIM = Path("config/rig.yaml"), Path("config/sim.yaml")


def _check_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rig", default="sim",
                        help="rig adapter NAME[:ARG], or a chain such as omega+sim (default: sim)")
    parser.add_argument("--protocol", type=Path,
                        help="take the rig and simulation configuration and the scene from it")
    parser.add_argument("--config", type=Path,
                        help=f"rig configuration (default: the protocol's, else {CONFIG})")
    parser.add_argument("--sim", type=Path,
                        help=f"simulation configuration (default: the protocol's, else {SIM})")
    plugin_options(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON list of rows")


def _request(args: argparse.Namespace):
    """The rig configuration, the registry, the adapter's name and its request."""
    from dualtip.supervisor.inputs.protocol import Scene, SphereSpec
    from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
    from dualtip.supervisor.registry import SetupRequest, build_registry
    from dualtip.supervisor.run import RunOptions, adapter_name, load_checked, setup_request

    if args.protocol is not None:
        options = RunOptions(protocol=args.protocol, config=args.config, sim=args.sim,
                             rig=args.rig, plugins=tuple(args.plugin),
                             disabled=tuple(args.disable_plugin))
        loaded, registry = load_checked(options)
        adapter, request = setup_request(loaded, options, loaded.protocol.seed, registry)
        return loaded.rig, registry, adapter, request
    config = args.config or CONFIG
    if not config.is_file():
        raise InputError(config, None, "--config",
                         "no such file (give --config RIG.yaml or --protocol PROTOCOL)")
    rig = load_model(RigConfig, config)
    registry = build_registry(args.plugin, disable=args.disable_plugin)
    adapter, argument = adapter_name(args.rig)
    scene = Scene(spheres=[SphereSpec(id="check", position=(0.0, 0.0), radius=2.5e-6)])
    request = SetupRequest(sim_path=args.sim or SIM, scene=scene, seed=1, argument=argument,
                           options={"tasks": (), "registry": registry})
    return rig, registry, adapter, request


@command("check", "conformance and bring-up checks of a rig adapter: reads at the rate, "
         "small moves read back, zero force and a gentle spring, stop and hold, limits "
         "(exit 0 all passed, 1 a check failed, 2 bad input)", _check_options)
def check_command(args: argparse.Namespace) -> int:
    from dualtip.supervisor.inputs.validate import check_request
    from dualtip.supervisor.rig import split_built
    from dualtip.supervisor.testing import run_checks

    rig, registry, adapter, request = _request(args)
    factory = registry.get("rig_adapters", adapter)
    check_request(factory, rig, request)
    setup, _ = split_built(factory(rig, request))  # a check scores nothing: no evaluator
    try:
        outcomes = run_checks(setup, rig)
    finally:
        if setup.close is not None:
            setup.close()
    rows = [{"check": o.check, "result": o.status, "detail": o.detail} for o in outcomes]
    if args.json:
        print(json.dumps(rows))
    else:
        width = max(len("check"), *(len(row["check"]) for row in rows))
        print(f"{'check'.ljust(width)}  result  detail")
        for row in rows:
            print(f"{row['check'].ljust(width)}  {row['result'].ljust(6)}  {row['detail']}")
        failed = sum(not o.passed for o in outcomes)
        print(f"rig adapter {args.rig!r}: "
              + (f"{failed} check(s) FAILED" if failed else "every check passed"))
    return EXIT_OK if all(o.passed for o in outcomes) else EXIT_FAILED
