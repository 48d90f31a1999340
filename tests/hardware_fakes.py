"""Stand-ins for the vendor libraries, at their API boundary, for the hardware adapters' tests.

Each fake is a module tree put in ``sys.modules`` (``install``) with the vendor's names and
signatures, backed by a small model of the device that tests script and inspect:

- ``FakeOmega`` behind ``forcedimension_core.dhd``/``drd``/``constants``: a handle whose
  position, velocity and button follow a script (one step per ``getPosition``), forces
  recorded as rendered (within ``setMaxForce``), calls refused from a given point on;
- ``FakePIController`` behind ``pipython.GCSDevice``/``GCSError`` (and the socket gateway):
  GCS semantics — servo, referencing, travel range (``TMN?``/``TMX?``), velocity, ``MOV``
  refused outside the range or with the servo off, errors queued for ``ERR?`` or raised at
  once while ``errcheck`` is on, an error injected at a given ``POS?``; ``gcs_answer``
  executes the same controller's GCS 2 command lines as text, for the real PIPython;
- ``FakeDAQ`` behind ``nidaqmx`` (``Task``, ``constants``, ``errors``, ``stream_readers``,
  ``stream_writers``): inputs given per physical channel (a value or a function of the read
  index), outputs recorded, reads that time out (DAQmx error −200284) from a given read.

Missing libraries and devices are modelled too: ``absent_modules`` makes an import fail as a
missing package does; ``FakeOmega(present=False)``, ``FakePIController`` not at the
address, ``FakeDAQ(driver=False)``.
"""

from __future__ import annotations

import enum
import importlib.machinery
import math
import sys
from collections.abc import Callable
from types import ModuleType

__all__ = [
    "DIODE_CHANNELS",
    "NANOSTAGE_PI",
    "TUBE_CHANNELS",
    "FakeDAQ",
    "FakeOmega",
    "FakePIController",
    "absent_modules",
    "daq_modules",
    "free_tips_daq",
    "gcs_answer",
    "install",
    "omega_modules",
    "pi_modules",
    "with_hardware",
]


def _module(name: str, **attributes) -> ModuleType:
    module = ModuleType(name)
    module.__spec__ = importlib.machinery.ModuleSpec(name, None)
    module.__dict__.update(attributes)
    return module


def install(monkeypatch, modules: dict[str, ModuleType | None]) -> None:
    """Put ``modules`` in ``sys.modules`` for one test (None: the import fails)."""
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)


def absent_modules(*names: str) -> dict[str, None]:
    """``sys.modules`` entries that make ``import name`` raise ``ModuleNotFoundError``."""
    return dict.fromkeys(names)


# -- Force Dimension --------------------------------------------------------------------------


class ErrorNum(enum.IntEnum):
    """``forcedimension_core.constants.ErrorNum`` (the values used here)."""

    NO_ERROR = 0
    COM = 2
    NO_DEVICE_FOUND = 5
    TIMEOUT = 7


class FakeOmega:
    """A Force Dimension device as ``dhd``/``drd`` see it.

    ``script(step)`` (called on each ``getPosition``, step 0, 1, …) may set ``position``,
    ``velocity`` (device frame, m, m/s) and ``button``; ``refuse`` names a dhd call that
    fails (returns −1, error COM) from now on.
    """

    def __init__(self, *, present: bool = True, initialized: bool = True,
                 name: str = "omega.3", script: Callable[[FakeOmega, int], None] | None = None):
        self.present, self.initialized, self.name, self.script = present, initialized, name, script
        self.position = [0.0, 0.0, 0.0]
        self.velocity = [0.0, 0.0, 0.0]
        self.button = True
        self.force = [0.0, 0.0, 0.0]
        self.forces: list[tuple[float, float, float]] = []
        self.max_force = math.inf
        self.enabled = self.gravity = self.opened = self.closed = self.regulating = False
        self.braked = 0
        self.auto_inits = self.check_inits = 0
        self.steps = 0
        self.velocity_ready = True
        self.refuse: str | None = None
        self.error = ErrorNum.NO_ERROR

    def call(self, name: str) -> bool:
        if self.refuse == name:
            self.error = ErrorNum.COM
            return False
        return True


def omega_modules(device: FakeOmega) -> dict[str, ModuleType]:
    """The ``forcedimension_core`` package tree over ``device``."""
    ok = 0

    def status(name: str) -> int:
        return ok if device.call(name) else -1

    def getPosition(out, ID=-1):
        if not device.call("getPosition"):
            return -1
        if device.script is not None:
            device.script(device, device.steps)
        device.steps += 1
        out[0], out[1], out[2] = device.position
        return ok

    def getLinearVelocity(out, ID=-1):
        if not device.call("getLinearVelocity"):
            return -1
        if not device.velocity_ready:
            device.error = ErrorNum.TIMEOUT
            return -1
        out[0], out[1], out[2] = device.velocity
        return ok

    def getButton(index, ID=-1):
        if not device.call("getButton"):
            return -1
        return 1 if device.button else 0

    def setForce(f, ID=-1):
        if not device.call("setForce"):
            return -1
        force = [float(v) for v in f[:3]]
        norm = math.sqrt(sum(v * v for v in force))
        if norm > device.max_force:
            force = [v * device.max_force / norm for v in force]
        device.force = force
        device.forces.append(tuple(force))
        return ok

    def getForce(out, ID=-1):
        if not device.call("getForce"):
            return -1
        out[0], out[1], out[2] = device.force
        return ok

    def enableForce(enable, ID=-1):
        device.enabled = bool(enable)
        return status("enableForce")

    def setGravityCompensation(enable, ID=-1):
        device.gravity = bool(enable)
        return status("setGravityCompensation")

    def setMaxForce(limit, ID=-1):
        device.max_force = limit if limit >= 0 else math.inf
        return status("setMaxForce")

    def stop(ID=-1):
        device.braked += 1
        device.enabled = False
        device.force = [0.0, 0.0, 0.0]
        return ok

    def close(ID=-1):
        device.closed = True
        return ok

    dhd = _module(
        "forcedimension_core.dhd", getPosition=getPosition, getLinearVelocity=getLinearVelocity,
        getButton=getButton, setForce=setForce, getForce=getForce, enableForce=enableForce,
        setGravityCompensation=setGravityCompensation, setMaxForce=setMaxForce,
        setEffectorMass=lambda mass, ID=-1: status("setEffectorMass"), stop=stop, close=close,
        getSystemName=lambda ID=-1: device.name,
        errorGetLast=lambda: device.error,
        errorGetLastStr=lambda: {ErrorNum.COM: "communication error between the host and "
                                 "the device", ErrorNum.NO_DEVICE_FOUND: "no device found",
                                 ErrorNum.TIMEOUT: "timeout"}.get(device.error, "no error"),
    )

    def open_device(*args):
        if not device.present:
            device.error = ErrorNum.NO_DEVICE_FOUND
            return -1
        device.opened = True
        return 0

    def autoInit(ID=-1):
        device.auto_inits += 1
        device.initialized = True
        device.regulating = True
        return ok

    def checkInit(ID=-1):
        device.check_inits += 1
        device.initialized = True
        device.regulating = True
        return ok

    def drd_stop(force_on, ID=-1):
        device.regulating = False
        return ok

    drd = _module(
        "forcedimension_core.drd", open=open_device, openID=open_device,
        isInitialized=lambda ID=-1: device.initialized, autoInit=autoInit, checkInit=checkInit,
        isRunning=lambda ID=-1: device.regulating, stop=drd_stop, close=close,
    )
    constants = _module("forcedimension_core.constants", ErrorNum=ErrorNum)
    package = _module("forcedimension_core", dhd=dhd, drd=drd, constants=constants)
    return {"forcedimension_core": package, "forcedimension_core.dhd": dhd,
            "forcedimension_core.drd": drd, "forcedimension_core.constants": constants}


# -- Physik Instrumente -----------------------------------------------------------------------

GCS_MESSAGES = {
    2: "Unknown command", 5: "Unallowable move attempted on unreferenced axis, or move "
    "attempted with servo off", 7: "Position out of limits", 10: "Controller was stopped by "
    "command", 1024: "Motion error: position error too large, servo is switched off "
    "automatically", -7: "Timeout while receiving an answer", -9: "Unable to connect",
}


class FakeGCSError(Exception):
    """``pipython.GCSError``: ``val`` the GCS error code, its text as ``str()``."""

    def __init__(self, value, message: str = ""):
        super().__init__()
        self.val = value.val if isinstance(value, FakeGCSError) else value
        self.msg = f"{GCS_MESSAGES.get(self.val, 'GCS error')} ({self.val})"
        if message:
            self.msg += f": {message}"

    def __str__(self) -> str:
        return self.msg


class FakePIController:
    """A PI controller (E-727 class) with three axes; positions in its unit (µm).

    GCS semantics: ``MOV`` refused (error 5) with the servo off and (error 7) outside
    TMN…TMX, else the stage is there at once; ``HLT`` leaves error 10; an error is raised by
    the command that caused it while ``errcheck`` is on, else kept for ``ERR?``.
    ``fail_at_read`` (a ``POS?`` count) queues error ``fail_code`` there, as a motion error
    would; ``not_ready`` polls of ``IsControllerReady`` pass while a reference move runs.
    """

    def __init__(self, *, axes=("1", "2", "3"), low: float = 0.0, high: float = 100.0,
                 velocity: float = 1000.0, referenced: bool = True,
                 idn: str = "(c)2024 Physik Instrumente (PI) GmbH & Co. KG, E-727, 0123456789, "
                            "01.22"):
        self.axes = list(axes)
        self.low = dict.fromkeys(self.axes, low)
        self.high = dict.fromkeys(self.axes, high)
        self.velocity = dict.fromkeys(self.axes, velocity)
        self.referenced = dict.fromkeys(self.axes, referenced)
        self.servo = dict.fromkeys(self.axes, False)
        self.position = {a: (low + high) / 2.0 for a in self.axes}
        self.idn = idn
        self.errcheck = True
        self.error = 0
        self.moves: list[list[float]] = []
        self.halts = 0
        self.reads = 0
        self.references = 0
        self.not_ready = 0
        self.fail_at_read: int | None = None
        self.fail_code = 1024
        self.connected = self.closed = False
        self.timeout_ms: int | None = None

    def command(self, code: int = 0) -> None:
        """A command's outcome: its error is raised at once while ``errcheck`` is on."""
        if code:
            self.error = self.error or code
        if self.errcheck and self.error:
            error, self.error = self.error, 0
            raise FakeGCSError(error)

    def set_servo(self, axes, values) -> int:
        for axis, value in zip(axes, values, strict=True):
            self.servo[axis] = bool(value)
        return 0

    def set_velocity(self, axes, values) -> int:
        for axis, value in zip(axes, values, strict=True):
            self.velocity[axis] = float(value)
        return 0

    def move(self, axes, values) -> int:
        if not all(self.servo[a] for a in axes):
            return 5
        if not all(self.low[a] <= v <= self.high[a] for a, v in zip(axes, values, strict=True)):
            return 7
        for axis, value in zip(axes, values, strict=True):
            self.position[axis] = float(value)
        self.moves.append([float(v) for v in values])
        return 0

    def positions(self, axes) -> dict[str, float]:
        self.reads += 1
        if self.fail_at_read is not None and self.reads >= self.fail_at_read:
            self.error = self.error or self.fail_code
            self.fail_at_read = None
        return {a: self.position[a] for a in axes}

    def reference(self, axes) -> int:
        self.references += 1
        for axis in axes:
            self.referenced[axis] = True
        return 0

    def halt(self) -> None:
        self.halts += 1
        self.error = self.error or 10

    def ready(self) -> bool:
        if self.not_ready:
            self.not_ready -= 1
            return False
        return True

    def take_error(self) -> int:
        error, self.error = self.error, 0
        return error


class FakeGCSDevice:
    """``pipython.GCSDevice`` over the controllers at known addresses (``library``: False
    when PI's GCS library is missing: every connection but the socket gateway fails as
    PIPython's does)."""

    def __init__(self, controllers: dict[str, FakePIController], gateway=None,
                 library: bool = True):
        object.__setattr__(self, "_controllers", controllers)
        object.__setattr__(self, "_library", library)
        object.__setattr__(self, "_c", None)
        if gateway is not None:
            self._connect(gateway.host, through_library=False)

    def _connect(self, address: str, through_library: bool = True) -> None:
        if through_library and not self._library:
            raise OSError("/opt/dualtip/libpi_pi_gcs2.so not found")
        controller = self._controllers.get(address)
        if controller is None:
            raise FakeGCSError(-9, f"no controller at {address}")
        controller.connected = True
        object.__setattr__(self, "_c", controller)

    def __setattr__(self, name, value):
        if name == "errcheck":
            self._c.errcheck = bool(value)
        elif name == "timeout":
            self._c.timeout_ms = int(value)
        else:
            raise AttributeError(name)

    def ConnectTCPIP(self, ipaddress, ipport=50000):
        self._connect(ipaddress)

    def ConnectUSB(self, serialnum, pid=None, vid=0x1A72):
        self._connect(f"usb:{serialnum}")

    def ConnectRS232(self, comport, baudrate):
        self._connect(f"rs232:{comport}")

    def CloseConnection(self):
        self._c.connected = False
        self._c.closed = True

    def qIDN(self):
        return self._c.idn + "\n"

    def qSAI(self):
        return list(self._c.axes)

    def SVO(self, axes, values=None):
        self._c.command(self._c.set_servo(axes, values))

    def qFRF(self, axes=None):
        return {a: self._c.referenced[a] for a in axes}

    def FRF(self, axes=None):
        self._c.command(self._c.reference(axes))

    def IsControllerReady(self):
        return self._c.ready()

    def qTMN(self, axes=None):
        return {a: self._c.low[a] for a in axes}

    def qTMX(self, axes=None):
        return {a: self._c.high[a] for a in axes}

    def VEL(self, axes, values=None):
        self._c.command(self._c.set_velocity(axes, values))

    def qVEL(self, axes=None):
        return {a: self._c.velocity[a] for a in axes}

    def MOV(self, axes, values=None):
        self._c.command(self._c.move(axes, values))

    def qPOS(self, axes=None):
        return self._c.positions(axes)

    def HLT(self, axes=None, noraise=False):
        self._c.halt()
        if not noraise:
            self._c.command()

    def qERR(self):
        return self._c.take_error()


def gcs_answer(controller: FakePIController, line: str) -> str | None:
    """One GCS 2 command line, as a controller's firmware executes it: the answer of a query
    (lines joined by " \\n", as GCS writes them), None for a command."""
    if line == chr(7):
        return chr(177 if controller.ready() else 176)
    name, *words = line.split()
    axes = words or controller.axes
    pairs = words[0::2], words[1::2]
    queries = {"POS?": lambda: controller.positions(axes), "TMN?": lambda: controller.low,
               "TMX?": lambda: controller.high, "VEL?": lambda: controller.velocity,
               "FRF?": lambda: {a: int(v) for a, v in controller.referenced.items()}}
    if name == "*IDN?":
        return controller.idn + "\n"
    if name == "CSV?":
        return "2.0\n"
    if name == "ERR?":
        return f"{controller.take_error()}\n"
    if name == "SAI?":
        return " \n".join(controller.axes) + "\n"
    if name in queries:
        values = queries[name]()
        text = {a: str(v) if isinstance(v, int) else f"{v:.6f}" for a, v in values.items()}
        return " \n".join(f"{a}={text[a]}" for a in axes) + "\n"
    commands = {
        "SVO": lambda: controller.set_servo(pairs[0], [v == "1" for v in pairs[1]]),
        "VEL": lambda: controller.set_velocity(pairs[0], map(float, pairs[1])),
        "MOV": lambda: controller.move(pairs[0], [float(v) for v in pairs[1]]),
        "FRF": lambda: controller.reference(axes),
        "HLT": lambda: controller.halt() or 0,
    }
    code = commands[name]() if name in commands else 2
    if code:
        controller.error = controller.error or code
    return None


class FakePISocket:
    """``pipython.pidevice.interfaces.pisocket.PISocket``: a gateway to ``host``."""

    def __init__(self, host="localhost", port=50000):
        self.host, self.port = host, port


def pi_modules(controllers: dict[str, FakePIController], *,
               library: bool = True) -> dict[str, ModuleType]:
    """The ``pipython`` package tree over controllers by address (``host``,
    ``usb:SERIAL``, ``rs232:PORT``); ``library``: PI's GCS library is installed."""

    def GCSDevice(devname="", gcsdll="", gateway=None):
        return FakeGCSDevice(controllers, gateway, library)

    pisocket = _module("pipython.pidevice.interfaces.pisocket", PISocket=FakePISocket)
    interfaces = _module("pipython.pidevice.interfaces", pisocket=pisocket)
    pidevice = _module("pipython.pidevice", interfaces=interfaces)
    package = _module("pipython", GCSDevice=GCSDevice, GCSError=FakeGCSError, pidevice=pidevice)
    return {"pipython": package, "pipython.pidevice": pidevice,
            "pipython.pidevice.interfaces": interfaces,
            "pipython.pidevice.interfaces.pisocket": pisocket}


# -- NI-DAQmx ---------------------------------------------------------------------------------


class TerminalConfiguration(enum.Enum):
    RSE = 10083
    NRSE = 10078
    DIFF = 10106
    PSEUDO_DIFF = 12529
    DEFAULT = -1


class DaqError(Exception):
    """``nidaqmx.errors.DaqError``."""

    def __init__(self, message, error_code, task_name=""):
        super().__init__(f"{message}\nStatus Code: {error_code}")
        self.error_code = int(error_code)


class DaqNotFoundError(Exception):
    """``nidaqmx.errors.DaqNotFoundError``: the NI-DAQmx driver is not installed."""


SAMPLES_NOT_YET_AVAILABLE = -200284
INVALID_CHANNEL = -200170


class FakeDAQ:
    """An NI-DAQmx device: ``inputs`` maps a physical channel to volts (a number, or a
    function of the read index); ``outputs`` keeps every volt written per channel."""

    def __init__(self, inputs: dict[str, object], outputs: tuple[str, ...] = (), *,
                 driver: bool = True):
        self.inputs = dict(inputs)
        self.outputs = {name: [] for name in outputs}
        self.driver = driver
        self.reads = 0
        self.timeout_at: int | None = None
        self.tasks: list[FakeTask] = []
        self.channel_settings: dict[str, dict] = {}

    def value(self, channel: str) -> float:
        source = self.inputs[channel]
        return float(source(self.reads) if callable(source) else source)


class _Channels:
    def __init__(self, task: FakeTask, kind: str):
        self._task, self._kind = task, kind

    def add_ai_voltage_chan(self, physical_channel, name_to_assign_to_channel="",
                            terminal_config=TerminalConfiguration.DEFAULT, min_val=-5.0,
                            max_val=5.0, units=None, custom_scale_name=""):
        return self._add(physical_channel, self._task.daq.inputs,
                         terminal=terminal_config, range=(min_val, max_val))

    def add_ao_voltage_chan(self, physical_channel, name_to_assign_to_channel="",
                            min_val=-10.0, max_val=10.0, units=None, custom_scale_name=""):
        return self._add(physical_channel, self._task.daq.outputs, range=(min_val, max_val))

    def _add(self, physical: str, known, **settings):
        if physical not in known:
            raise DaqError(f"Physical channel specified does not exist: {physical}",
                           INVALID_CHANNEL)
        self._task.channels.append(physical)
        self._task.daq.channel_settings[physical] = settings
        return physical


class FakeTask:
    """``nidaqmx.Task``."""

    def __init__(self, daq: FakeDAQ, new_task_name=""):
        if not daq.driver:
            raise DaqNotFoundError("Could not find an installation of NI-DAQmx. Please ensure "
                                   "that NI-DAQmx is installed on this machine.")
        self.daq, self.name = daq, new_task_name
        self.channels: list[str] = []
        self.ai_channels = _Channels(self, "ai")
        self.ao_channels = _Channels(self, "ao")
        self.in_stream = self.out_stream = self
        self.started = self.closed = False
        daq.tasks.append(self)

    def start(self):
        self.started = True

    def stop(self):
        self.started = False

    def close(self):
        self.closed = True


class FakeReader:
    """``nidaqmx.stream_readers.AnalogMultiChannelReader``."""

    def __init__(self, task_in_stream: FakeTask):
        self._task = task_in_stream

    def read_one_sample(self, data, timeout=10):
        daq = self._task.daq
        if daq.timeout_at is not None and daq.reads >= daq.timeout_at:
            raise DaqError("Some or all of the samples requested have not yet been acquired.",
                           SAMPLES_NOT_YET_AVAILABLE)
        for index, channel in enumerate(self._task.channels):
            data[index] = daq.value(channel)
        daq.reads += 1


class FakeWriter:
    """``nidaqmx.stream_writers.AnalogMultiChannelWriter``."""

    def __init__(self, task_out_stream: FakeTask, auto_start=True):
        self._task = task_out_stream

    def write_one_sample(self, data, timeout=10):
        for index, channel in enumerate(self._task.channels):
            self._task.daq.outputs[channel].append(float(data[index]))


def daq_modules(daq: FakeDAQ) -> dict[str, ModuleType]:
    """The ``nidaqmx`` package tree over ``daq``."""
    constants = _module("nidaqmx.constants", TerminalConfiguration=TerminalConfiguration)
    errors = _module("nidaqmx.errors", DaqError=DaqError, DaqNotFoundError=DaqNotFoundError)
    readers = _module("nidaqmx.stream_readers", AnalogMultiChannelReader=FakeReader)
    writers = _module("nidaqmx.stream_writers", AnalogMultiChannelWriter=FakeWriter)
    package = _module("nidaqmx", Task=lambda new_task_name="": FakeTask(daq, new_task_name),
                      constants=constants, errors=errors, stream_readers=readers,
                      stream_writers=writers)
    return {"nidaqmx": package, "nidaqmx.constants": constants, "nidaqmx.errors": errors,
            "nidaqmx.stream_readers": readers, "nidaqmx.stream_writers": writers}


# -- configuration ----------------------------------------------------------------------------

NANOSTAGE_PI = {"connection": {"kind": "tcpip", "host": "192.168.0.10"}, "unit": "1 um"}
"""A nanostage controller: 0…100 µm axes (FakePIController's default) at 192.168.0.10."""
DIODE_CHANNELS = {
    "I": {"sum": "Dev1/ai0", "vertical": "Dev1/ai1", "lateral": "Dev1/ai2",
          "amplitude": "Dev1/ai3", "amplitude_gain": 2.0},
    "II": {"sum": "Dev1/ai4", "vertical": "Dev1/ai5", "lateral": "Dev1/ai6",
           "amplitude": "Dev1/ai7", "amplitude_gain": 2.0},
}
TUBE_CHANNELS = {"channels": ["Dev1/ao0", "Dev1/ao1", "Dev1/ao2"],
                 "gain": ["1 um/V", "1 um/V", "1 um/V"], "offset": [0.0, 0.0, 0.0]}


def with_hardware(rig, **hardware):
    """``rig`` (a ``RigConfig``) with a ``hardware:`` section, validated."""
    from dualtip.supervisor.inputs.hardware import Hardware

    return rig.model_copy(update={"hardware": Hardware.model_validate(hardware)})


def free_tips_daq(amplitude_V: float = 0.2, vertical_V: float = 0.1, sum_V: float = 5.0,
                  **overrides) -> FakeDAQ:
    """A DAQ wired as ``DIODE_CHANNELS`` and ``TUBE_CHANNELS``: both tips free (lock-in at
    ``amplitude_V``, vertical at ``vertical_V``, sum at ``sum_V``)."""
    inputs = {}
    for tip in ("I", "II"):
        wiring = DIODE_CHANNELS[tip]
        inputs.update({wiring["sum"]: sum_V, wiring["vertical"]: vertical_V,
                       wiring["lateral"]: 0.0, wiring["amplitude"]: amplitude_V})
    inputs.update(overrides)
    return FakeDAQ(inputs, tuple(TUBE_CHANNELS["channels"]))
