"""The ``pi`` adapter through the real PIPython (when installed: ``pip install
'dualtip[pi]'``), its ``GCSDevice`` talking GCS 2 text to a stand-in controller through a
gateway: PIPython's own command formatting, answer parsing and error checking between the
adapter and the device. Skipped where PIPython is not installed (the test extra does not
install it; the stand-in of ``test_hardware_pi.py`` covers the adapter there)."""

from __future__ import annotations

import math

import pytest
from dualtip.plugins.pi.stage import open_controller
from dualtip.supervisor.devices import DeviceFaults
from dualtip.supervisor.inputs.hardware import PIController
from hardware_fakes import FakePIController, gcs_answer

pipython = pytest.importorskip("pipython")
PIGateway = pytest.importorskip("pipython.pidevice.interfaces.pigateway").PIGateway


class TextGateway(PIGateway):
    """A PIPython gateway whose far end is ``controller`` executing GCS 2 text."""

    def __init__(self, controller: FakePIController):
        self._controller, self._answer, self._timeout = controller, "", 7000
        self.sent: list[str] = []

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc_val, exc_tb):
        self.close()

    def __str__(self) -> str:
        return "TextGateway()"

    @property
    def timeout(self):
        return self._timeout

    def settimeout(self, value):
        self._timeout = value

    @property
    def connected(self):
        return not self._controller.closed

    @property
    def connectionid(self):
        return 0

    def send(self, msg):
        for line in msg.splitlines():
            self.sent.append(line)
            answer = gcs_answer(self._controller, line)
            if answer is not None:
                self._answer += answer

    def read(self):
        answer, self._answer = self._answer, ""
        return answer

    def flush(self):
        self._answer = ""

    def close(self):
        self._controller.closed = True

    def unload(self):
        self.close()


def open_through_pipython(rig_config, controller, faults, **settings):
    gateways = []

    def gateway(host, port):
        gateways.append(TextGateway(controller))
        return gateways[-1]

    stage = open_controller(
        pipython, "nanostage",
        PIController.model_validate({"connection": {"kind": "tcpip", "host": "pi", "via": "socket"},
                                     **settings}),
        rig_config.stages.nanostage, rate=rig_config.rate, faults=faults,
        socket_gateway=gateway)
    return stage, gateways[0]


def test_pipython_brings_the_stage_up_moves_it_and_reads_it_back(rig_config):
    controller, faults = FakePIController(), DeviceFaults()
    stage, gateway = open_through_pipython(rig_config, controller, faults, unit=1e-6)
    assert stage.identity.startswith("(c)2024 Physik Instrumente (PI)")
    assert all(controller.servo.values())
    stage.move(1e-6, -2e-6, 0.5e-6)
    assert controller.position == pytest.approx({"1": 51.0, "2": 48.0, "3": 50.5})
    out = [0.0, 0.0, 0.0]
    stage.readback(out)
    assert out == pytest.approx([1e-6, -2e-6, 0.5e-6])
    assert "ERR?" not in gateway.sent[-2:] and any(s.startswith("MOV") for s in gateway.sent)


def test_a_motion_error_reaches_the_adapter_through_pipython(rig_config):
    controller, faults = FakePIController(), DeviceFaults()
    stage, _ = open_through_pipython(rig_config, controller, faults, error_poll=1e-3)
    controller.fail_at_read = 1
    out = [0.0, 0.0, 0.0]
    stage.readback(out)
    stage.readback(out)
    assert all(math.isnan(v) for v in out) and controller.halts == 1
    assert "ERR?" in faults.reason and "1024" in faults.reason


def test_stop_halts_through_pipython_without_a_fault(rig_config):
    controller, faults = FakePIController(), DeviceFaults()
    stage, _ = open_through_pipython(rig_config, controller, faults, error_poll=1e-3)
    stage.halt()
    out = [0.0, 0.0, 0.0]
    stage.readback(out)
    assert controller.halts == 1 and faults.reason is None and math.isfinite(out[0])
