"""What every klwind_ros node shares: parameter declaration, config errors, the main loop."""
from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

EXIT_CONFIG_ERROR = 2


class ConfigError(RuntimeError):
    """A parameter or file a node cannot work with; the message names it and what is wrong."""


class StopNode(Exception):
    """Raised from a callback when the node's work is done; ``code`` is the exit status."""

    def __init__(self, code: int = 0) -> None:
        super().__init__(code)
        self.code = code


def declare(node: Node, name: str, default, description: str,
            float_range: tuple[float, float] | None = None,
            int_range: tuple[int, int] | None = None, read_only: bool = True,
            dynamic_typing: bool = False):
    """Declare a parameter with a description (and range) and return its value.

    Parameters are read-only unless ``read_only=False``: a node declares a parameter dynamic
    only where it honours a change at run time (and checks it in its set-parameters callback).

    Float (and float-list) parameters accept integers: ``-p w_ref:=2`` on the command line
    arrives as an integer and is converted here, so users do not meet a type error. A value
    of the wrong type or out of range raises :class:`ConfigError` naming the parameter.
    """
    desc = ParameterDescriptor(description=description, read_only=read_only)
    is_float = isinstance(default, float)
    is_float_list = isinstance(default, list) and all(isinstance(v, float) for v in default)
    if is_float or is_float_list or dynamic_typing:
        desc.dynamic_typing = True
    if is_float and float_range is not None:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(float_range[0]), to_value=float(float_range[1]), step=0.0)]
    if isinstance(default, int) and not isinstance(default, bool) and int_range is not None:
        desc.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1],
                                           step=1)]
    try:
        value = node.declare_parameter(name, default, desc).value
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        raise ConfigError(f'parameter {name}: {_first_line(exc)}') from None
    if is_float:
        value = as_float(name, value)
        if float_range is not None and not float_range[0] <= value <= float_range[1]:
            raise ConfigError(f'parameter {name}: {value} is outside '
                              f'[{float_range[0]}, {float_range[1]}]')
    elif is_float_list:
        if not isinstance(value, (list, tuple)) and not hasattr(value, 'tolist'):
            raise ConfigError(f'parameter {name}: expected a list of numbers, got {value!r}')
        value = [as_float(name, v) for v in list(value)]
    return value


def declare_spec(node: Node, spec, read_only: bool = True, description: str | None = None):
    """Declare a parameter from a :class:`~klwind_ros.core.control.config.ParameterSpec`
    (``description``: in place of the spec's).

    Its type is not fixed for rclpy: the owner's config checks it (at start and in the
    set-parameters callback), so that a value of the wrong type is refused with a reason that
    names the parameter, as every other bad value is."""
    rng = spec.range
    is_int = isinstance(spec.default, int) and not isinstance(spec.default, bool)
    return declare(node, spec.name, spec.default, description or spec.description,
                   float_range=rng if isinstance(spec.default, float) else None,
                   int_range=rng if is_int else None, read_only=read_only,
                   dynamic_typing=True)


def _rcl_reason(exc: BaseException) -> str:
    """What rcl says is wrong, without the source locations it appends (', at file:line')."""
    text = _first_line(exc).removeprefix('failed to initialize rcl: ')
    return text.split(', at ')[0]


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def as_float(name: str, value) -> float:
    """A parameter value as float (integers accepted), or ConfigError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'parameter {name}: expected a number, got {value!r}')
    return float(value)


def node_help(name: str, doc: str) -> str:
    """What ``<node> --help`` prints: the module's docstring, how to set parameters, and the
    parameters with their defaults and meaning from ``config/<name>.yaml``."""
    from ..files import config_path
    path = config_path(f'{name}.yaml')
    lines = path.read_text().splitlines() if path.exists() else []
    start = next((i + 1 for i, line in enumerate(lines) if 'ros__parameters:' in line), None)
    params = [line[4:] for line in lines[start:]] if start is not None else []
    return '\n'.join([
        f'usage: ros2 run klwind_ros {name} [--ros-args -p NAME:=VALUE ... '
        '--params-file FILE]', '', doc.strip(), '',
        f'parameters (defaults from {path}):', *params])


def run(make_node: Callable[[], Node], args: Sequence[str] | None = None,
        on_exit: Callable[[Node], None] | None = None, help_text: str | None = None) -> int:
    """Init rclpy, build the node, spin until shutdown or Ctrl-C, clean up; return exit code.

    ``-h`` or ``--help`` before any ``--ros-args`` prints ``help_text`` (see
    :func:`node_help`) and returns 0 before anything starts: no node, no bag, no model.
    A :class:`ConfigError` while building or running the node is printed as one line naming
    the parameter or file, and the process exits with status 2.
    """
    argv = list(sys.argv[1:] if args is None else args)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if help_text is not None and ('-h' in own or '--help' in own):
        print(help_text)
        return 0
    try:
        rclpy.init(args=args)
    except RCLError as exc:        # the command line's own errors: a missing --params-file
        print(f'error: {_rcl_reason(exc)}', file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    node = None
    code = 0
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StopNode as stop:
        code = stop.code
    except RCLError:
        # A signal can shut the context down while spin builds its wait set: that is a
        # normal shutdown, not a failure. Anything else is re-raised.
        if rclpy.ok():
            raise
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        code = EXIT_CONFIG_ERROR
    finally:
        if node is not None:
            if on_exit is not None:
                try:
                    on_exit(node)
                except StopNode as stop:      # the clean-up itself failed, and said why
                    code = stop.code
            node.destroy_node()
        rclpy.try_shutdown()
    return code
