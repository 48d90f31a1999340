"""Device traces: what each vendor library would have delivered during a recorded run.

``write_traces(recording, folder, rig)`` turns a run recorded with ``dualtip run --record``
into one small HDF5 file per device, in the device's own terms — the Omega's positions in
its frame (axes permuted, mirrored, offset: ``OMEGA``), the PI controller's positions in µm
about its centre with one axis reversed (``PI``), the DAQ's photodiode and lock-in volts and
the piezotube's expected output volts (``DAQ``) — beside the recorded SI values they must
give back. The tests replay each trace through its adapter (``test_hardware_traces.py``);
the files are generated, never committed. From the command line::

    python tests/hardware_traces.py RUN.h5 FOLDER
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py
import numpy as np

__all__ = ["DAQ", "OMEGA", "PI", "read_trace", "write_traces"]

OMEGA = {"axes": ["y", "x", "z"], "directions": [1, -1, 1],
         "origin": [0.005, -0.002, 0.010], "force_ramp": "1 ms"}
"""The handle's x, y, z are the device's y, −x, z, about (5, −2, 10) mm of its frame."""
PI = {"connection": {"kind": "tcpip", "host": "192.168.0.10"}, "axes": ["A", "B", "C"],
      "directions": [-1, 1, 1], "unit": 1e-6, "centre": [25e-6, 25e-6, 5e-6],
      "error_poll": 1.0}
"""The nanostage's x is the controller's axis A reversed; positions in µm about 25, 25, 5."""
DAQ = {
    "photodiodes": {
        tip: {"sum": f"Dev1/ai{4 * i}", "vertical": f"Dev1/ai{4 * i + 1}",
              "lateral": f"Dev1/ai{4 * i + 2}", "amplitude": f"Dev1/ai{4 * i + 3}",
              "amplitude_gain": 2.5, "vertical_offset": 0.25}
        for i, tip in enumerate(("I", "II"))},
    "piezotube": {"channels": ["Dev1/ao0", "Dev1/ao1", "Dev1/ao2"],
                  "gain": [1.2e-6, 1.2e-6, 0.8e-6], "directions": [1, 1, -1],
                  "offset": [0.0, 0.0, 1.0]},
}
"""Lock-in outputs at 1/2.5 of the photodiode's amplitude volts, a 0.25 V vertical offset, a
tube of 1.2 µm/V in x, y and 0.8 µm/V in z (z reversed, offset 1 V)."""
SUM_V = 4.0
XYZ = "xyz"


def _columns(ticks, prefix: str, suffix: str = "_m") -> np.ndarray:
    return np.column_stack([ticks[f"{prefix}{a}{suffix}"] for a in XYZ])


def _omega(ticks) -> dict[str, np.ndarray]:
    handle = _columns(ticks, "handle_")
    force = _columns(ticks, "haptic_", "_N")
    index = ["xyz".index(a) for a in OMEGA["axes"]]
    position = np.zeros_like(handle)
    for k, axis in enumerate(index):
        position[:, axis] = handle[:, k] / OMEGA["directions"][k] + OMEGA["origin"][axis]
    return {"device_position_m": position, "handle_m": handle, "haptic_N": force}


def _pi(ticks) -> dict[str, np.ndarray]:
    read = _columns(ticks, "nanostage_read_")
    command = _columns(ticks, "nanostage_set_")
    centre = np.array(PI["centre"]) / PI["unit"]
    directions = np.array(PI["directions"])
    return {"controller_position": centre + directions * read / PI["unit"],
            "controller_target": centre + directions * command / PI["unit"],
            "readback_m": read, "setpoint_m": command}


def _daq(ticks, rig) -> dict[str, np.ndarray]:
    volts = np.zeros((len(ticks["t_s"]), 8))
    for i, tip in enumerate(("I", "II")):
        wiring, cantilever = DAQ["photodiodes"][tip], getattr(rig.cantilevers, tip)
        volts[:, 4 * i] = SUM_V
        volts[:, 4 * i + 1] = (ticks[f"force_{tip}_N"] / (cantilever.k_n * cantilever.S_n)
                               + wiring["vertical_offset"])
        volts[:, 4 * i + 3] = ticks[f"amplitude_{tip}_m"] / cantilever.beta / (
            wiring["amplitude_gain"])
    tube = DAQ["piezotube"]
    setpoint = _columns(ticks, "piezotube_set_")
    output = np.array(tube["offset"]) + (np.array(tube["directions"]) / np.array(tube["gain"])
                                         * setpoint)
    return {"input_V": volts, "piezotube_set_m": setpoint, "piezotube_out_V": output,
            "amplitude_m": np.column_stack([ticks["amplitude_I_m"], ticks["amplitude_II_m"]]),
            "force_N": np.column_stack([ticks["force_I_N"], ticks["force_II_N"]])}


def write_traces(recording: Path, folder: Path, rig, every: int = 4) -> dict[str, Path]:
    """One trace per device (``omega.h5``, ``pi.h5``, ``daq.h5``) from every ``every``-th
    tick of ``recording``; each keeps its device's settings as the attribute ``settings``."""
    from dualtip.supervisor.records.hdf5 import load

    ticks = {name: np.asarray(column)[::every] for name, column in load(recording).ticks.items()
             if name != "state" and name != "couplings"}
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for device, settings, data in (("omega", OMEGA, _omega(ticks)), ("pi", PI, _pi(ticks)),
                                   ("daq", DAQ, _daq(ticks, rig))):
        path = paths[device] = folder / f"{device}.h5"
        with h5py.File(path, "w") as trace:
            trace.attrs["settings"] = json.dumps(settings)
            trace.attrs["source"] = str(recording)
            trace["t_s"] = ticks["t_s"]
            for name, values in data.items():
                trace.create_dataset(name, data=values, compression="gzip")
    return paths


def read_trace(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """A trace's device settings and its datasets."""
    with h5py.File(path, "r") as trace:
        return (json.loads(trace.attrs["settings"]),
                {name: trace[name][()] for name in trace})


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from dualtip.supervisor.inputs.rig_config import RigConfig, load_model

    config = load_model(RigConfig, Path(__file__).resolve().parents[1] / "config" / "rig.yaml")
    for name, written in write_traces(Path(sys.argv[1]), Path(sys.argv[2]), config).items():
        print(f"{name}: {written} ({written.stat().st_size} bytes)")
