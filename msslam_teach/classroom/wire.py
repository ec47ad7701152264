"""Messages between the class grader and a student notebook's sandbox.

The grader never runs a student's code and never unpickles anything a
student's process sends. The two processes talk over one socket with the
messages of this module:

* **plain values go by copy** — ``None``, ``bool``, ``int``, ``float``,
  ``complex``, ``str``, ``bytes``, lists, tuples, dicts, sets, slices,
  ``range`` and NumPy arrays and scalars of numeric, boolean, text and date
  dtypes. A message is a JSON tree plus raw array buffers; the receiver
  builds genuine builtins and plain ``numpy.ndarray`` objects from it, so a
  student's subclass of ``int`` or ``ndarray`` (with an ``==`` that always
  says yes) arrives as the plain number or array it holds.
* **everything else goes by reference** — a *handle*. A student's function
  becomes a :class:`NotebookObject` in the grader: calling it sends the
  arguments over and waits for the result. An object the grader passes in
  (a map, a random generator, a robot) becomes a :class:`GraderObject` in the
  sandbox: its methods run in the grader, on the grader's own object, so a
  student's function that draws from ``rng`` or drives ``robot`` changes
  the grader's generator or robot, exactly as it would in one process.

What the notebook side may do with a grader object is limited by the
grader's *export policy* (:func:`grader_may_export`): read attributes whose
names are not ``__dunder__`` names and call methods; never set attributes.
Only instances of the teaching library's own classes and of NumPy's random
generators, and their bound methods, are handed out; modules, classes,
functions of other packages, files and paths are not, so no chain of
attribute reads reaches ``os``, ``open`` or the gradebook.

In the grader, a :class:`NotebookObject` refuses to be used as a truth
value or to be compared (``==`` is identity): a test's comparison is always
made between values the grader built itself.

Framing: 8 bytes (big-endian length), 4 bytes (JSON length), the JSON
``{"m": message, "b": [buffer lengths]}``, then the buffers. Messages above
:data:`MAX_MESSAGE` bytes, malformed JSON, unknown tags, object or
structured dtypes and buffers of the wrong size are refused with
:class:`WireError`.
"""

from __future__ import annotations

import builtins
import json
import math
import os
import select
import socket
import struct
import time
import types

import numpy as np

MAX_MESSAGE = 256 * 1024 * 1024
"""Largest message either side accepts (bytes)."""

MAX_DEPTH = 64
"""Deepest nesting of containers in one value."""

MAX_NODES = 2_000_000
"""Most container items and scalars in one value."""

MAX_NESTED_REQUESTS = 200
"""Deepest chain of calls back and forth (a call into the notebook that calls the grader that calls ...)."""

_KINDS = frozenset("biufcUSmM")
_HEADER = struct.Struct(">QI")

SAFE_EXCEPTIONS = {
    name: getattr(builtins, name)
    for name in (
        "ArithmeticError",
        "AssertionError",
        "AttributeError",
        "BufferError",
        "EOFError",
        "FloatingPointError",
        "IndexError",
        "KeyError",
        "LookupError",
        "MemoryError",
        "NameError",
        "NotImplementedError",
        "OverflowError",
        "RecursionError",
        "RuntimeError",
        "StopIteration",
        "TypeError",
        "UnboundLocalError",
        "UnicodeError",
        "ValueError",
        "ZeroDivisionError",
    )
}
"""Exceptions re-raised under their own type on the other side (a test may expect a ``ValueError``)."""


class WireError(Exception):
    """A message that breaks the rules above (or a value that cannot be sent)."""


class ChannelClosed(Exception):
    """The other side went away."""


class ChannelTimeout(Exception):
    """The other side did not answer before the deadline."""


class NotebookError(Exception):
    """An exception raised in the notebook whose type is not one of :data:`SAFE_EXCEPTIONS`."""


class _Unplain(Exception):
    pass


# ---------------------------------------------------------------- export policy

_POLICY_PACKAGES = ("msslam_teach.", "numpy.random.")
_POLICY_EXCLUDED = ("msslam_teach.classroom", "msslam_teach.grading")


def _module_allowed(module) -> bool:
    module = module or ""
    if module.startswith(_POLICY_EXCLUDED):
        return False
    return any(module.startswith(p) or module == p[:-1] for p in _POLICY_PACKAGES)


def grader_may_export(obj) -> bool:
    """May the grader hand ``obj`` to a notebook by reference?

    Yes for instances of the teaching library's classes (outside its
    grading code) and of ``numpy.random``'s (a ``Generator``), for their
    bound methods, and for the library's plain functions. No for modules,
    classes, other functions, files, paths and everything else.
    """
    if isinstance(obj, (types.ModuleType, type, types.CodeType, types.FrameType, types.TracebackType)):
        return False
    if isinstance(obj, (types.MethodType, types.BuiltinMethodType)):
        owner = getattr(obj, "__self__", None)
        if owner is None or isinstance(owner, (types.ModuleType, type)):
            return False
        return grader_may_export(owner)
    if isinstance(obj, types.FunctionType):
        return _module_allowed(getattr(obj, "__module__", ""))
    if callable(obj) and isinstance(obj, (types.BuiltinFunctionType, types.WrapperDescriptorType, types.MethodWrapperType)):
        return False
    return _module_allowed(type(obj).__module__)


def _library_class(module: str, qualname: str):
    """The class ``module.qualname`` of the teaching library (imported if need be), or None."""
    if not _module_allowed(module) or len(module) > 200 or len(qualname) > 200:
        return None
    import importlib

    try:
        obj = importlib.import_module(module)
    except Exception:  # not importable here
        return None
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
    return obj if isinstance(obj, type) else None


# ---------------------------------------------------------------- values


def _dtype_ok(dt: np.dtype) -> bool:
    return dt.kind in _KINDS and dt.fields is None and not dt.hasobject and dt.subdtype is None


class Codec:
    """Turns values into JSON trees plus buffers and back (one per channel)."""

    def __init__(self, channel):
        self.channel = channel

    # encoding -----------------------------------------------------------
    def encode(self, value):
        buffers: list = []
        count = [0]
        tree = self._enc(value, buffers, 0, count)
        return tree, buffers

    def _enc(self, v, bufs, depth, count):
        count[0] += 1
        if count[0] > MAX_NODES:
            raise WireError(f"value too large to send (more than {MAX_NODES} items)")
        if depth > MAX_DEPTH:
            raise WireError(f"value nested deeper than {MAX_DEPTH} levels")
        if v is None or type(v) is bool or type(v) is str:
            return v
        if type(v) in (NotebookObject, GraderObject, _Handle):
            return v._wire_ref(self.channel)
        if type(v) is int:
            return ["i", str(v)]
        if type(v) is float:
            return ["f", v.hex()]
        try:
            return self._enc_plain_ish(v, bufs, depth, count)
        except _Unplain:
            return self.channel.export(v)

    def _enc_plain_ish(self, v, bufs, depth, count):
        if isinstance(v, np.ndarray):
            arr = v.view(np.ndarray) if type(v) is not np.ndarray else v
            if _dtype_ok(arr.dtype):
                arr = np.ascontiguousarray(arr)
                bufs.append(arr.tobytes())
                return ["A", arr.dtype.str, list(arr.shape), len(bufs) - 1]
            if arr.dtype.kind == "O" and arr.dtype.fields is None:
                items = [self._enc(x, bufs, depth + 1, count) for x in arr.ravel(order="C").tolist()]
                return ["O", list(arr.shape), items]
            raise _Unplain
        if isinstance(v, np.generic):
            if _dtype_ok(v.dtype):
                bufs.append(np.asarray(v).tobytes())
                return ["N", v.dtype.str, len(bufs) - 1]
            raise _Unplain
        # subclasses of the builtins are sent as the builtin value they hold
        if isinstance(v, bool):
            return bool(v)
        if isinstance(v, int):
            return ["i", str(int.__index__(v))]
        if isinstance(v, float):
            return ["f", float.hex(float(v))]
        if isinstance(v, complex):
            return ["c", float.hex(complex.__getattribute__(v, "real")), float.hex(complex.__getattribute__(v, "imag"))]
        if isinstance(v, str):
            return str.__str__(v)
        if isinstance(v, (bytes, bytearray, memoryview)):
            bufs.append(bytes(v))
            return ["B", len(bufs) - 1]
        if isinstance(v, (list, tuple, dict, set, frozenset)) and type(v) not in (list, tuple, dict, set, frozenset):
            fields = getattr(type(v), "_fields", None)
            if isinstance(v, tuple) and isinstance(fields, tuple) and _module_allowed(type(v).__module__):
                return ["NT", type(v).__module__, type(v).__qualname__] + [self._enc(x, bufs, depth + 1, count) for x in tuple.__iter__(v)]
            # a container class of the library (a Scan, with its methods) goes by reference; any other
            # subclass is sent as the builtin container it is
            if self.channel.side == "grader" and _module_allowed(type(v).__module__):
                raise _Unplain
        if isinstance(v, list):
            return ["L"] + [self._enc(x, bufs, depth + 1, count) for x in list.__iter__(v)]
        if isinstance(v, tuple):
            return ["T"] + [self._enc(x, bufs, depth + 1, count) for x in tuple.__iter__(v)]
        if isinstance(v, dict):
            return ["D"] + [[self._enc(k, bufs, depth + 1, count), self._enc(x, bufs, depth + 1, count)] for k, x in dict.items(v)]
        if isinstance(v, (set, frozenset)):
            tag = "S" if isinstance(v, set) else "F"
            return [tag] + [self._enc(x, bufs, depth + 1, count) for x in (set.__iter__(v) if isinstance(v, set) else frozenset.__iter__(v))]
        if type(v) is slice:
            return ["Z", self._enc(v.start, bufs, depth + 1, count), self._enc(v.stop, bufs, depth + 1, count), self._enc(v.step, bufs, depth + 1, count)]
        if type(v) is range:
            return ["R", str(v.start), str(v.stop), str(v.step)]
        if v is Ellipsis:
            return ["E"]
        raise _Unplain

    # decoding -----------------------------------------------------------
    def decode(self, tree, buffers):
        count = [0]
        try:
            return self._dec(tree, buffers, 0, count)
        except WireError:
            raise
        except (ValueError, TypeError, OverflowError, MemoryError, RecursionError) as exc:
            raise WireError(f"malformed value in message ({type(exc).__name__})") from None

    def _dec(self, t, bufs, depth, count):
        count[0] += 1
        if count[0] > MAX_NODES:
            raise WireError("message holds too many items")
        if depth > MAX_DEPTH:
            raise WireError("message nested too deeply")
        if t is None or type(t) is bool or type(t) is str:
            return t
        if type(t) is not list or not t or type(t[0]) is not str:
            raise WireError(f"malformed value in message: {type(t).__name__}")
        tag = t[0]
        if tag == "i":
            if len(t) != 2 or type(t[1]) is not str or len(t[1]) > 4000:
                raise WireError("malformed integer")
            return int(t[1])
        if tag == "f":
            return self._float(t, 1)
        if tag == "c":
            if len(t) != 3:
                raise WireError("malformed complex")
            return complex(self._float(t, 1), self._float(t, 2))
        if tag in ("L", "T", "S", "F"):
            items = [self._dec(x, bufs, depth + 1, count) for x in t[1:]]
            if tag == "L":
                return items
            if tag == "T":
                return tuple(items)
            try:
                return set(items) if tag == "S" else frozenset(items)
            except TypeError:
                raise WireError("a set holds an unhashable item") from None
        if tag == "NT":
            if len(t) < 3 or type(t[1]) is not str or type(t[2]) is not str:
                raise WireError("malformed named tuple")
            items = [self._dec(x, bufs, depth + 1, count) for x in t[3:]]
            cls = _library_class(t[1], t[2])
            fields = getattr(cls, "_fields", None)
            if cls is not None and issubclass(cls, tuple) and isinstance(fields, tuple) and len(fields) == len(items):
                try:
                    return cls(*items)
                except Exception:  # the library's class refused the values: keep them as a tuple
                    pass
            return tuple(items)
        if tag == "D":
            out = {}
            for pair in t[1:]:
                if type(pair) is not list or len(pair) != 2:
                    raise WireError("malformed dict item")
                key = self._dec(pair[0], bufs, depth + 1, count)
                try:
                    out[key] = self._dec(pair[1], bufs, depth + 1, count)
                except TypeError:
                    raise WireError("a dict has an unhashable key") from None
            return out
        if tag == "A":
            if len(t) != 4 or type(t[2]) is not list or not all(type(n) is int and n >= 0 for n in t[2]) or len(t[2]) > 32:
                raise WireError("malformed array")
            dt = self._dtype(t[1])
            buf = self._buffer(bufs, t[3])
            n = math.prod(t[2])
            if n * dt.itemsize != len(buf):
                raise WireError("array buffer has the wrong size")
            return np.frombuffer(buf, dtype=dt).reshape(t[2]).copy() if n else np.empty(t[2], dtype=dt)
        if tag == "N":
            if len(t) != 3:
                raise WireError("malformed scalar")
            dt = self._dtype(t[1])
            buf = self._buffer(bufs, t[2])
            if len(buf) != dt.itemsize:
                raise WireError("scalar buffer has the wrong size")
            return np.frombuffer(buf, dtype=dt)[0].copy()
        if tag == "O":
            if len(t) != 3 or type(t[1]) is not list or type(t[2]) is not list or not all(type(n) is int and n >= 0 for n in t[1]) or len(t[1]) > 32:
                raise WireError("malformed object array")
            items = [self._dec(x, bufs, depth + 1, count) for x in t[2]]
            if len(items) != math.prod(t[1]):
                raise WireError("object array has the wrong number of items")
            out = np.empty(len(items), dtype=object)
            for i, x in enumerate(items):
                out[i] = x
            return out.reshape(t[1])
        if tag == "B":
            if len(t) != 2:
                raise WireError("malformed bytes")
            return bytes(self._buffer(bufs, t[1]))
        if tag == "Z":
            if len(t) != 4:
                raise WireError("malformed slice")
            return slice(*(self._dec(x, bufs, depth + 1, count) for x in t[1:]))
        if tag == "R":
            if len(t) != 4 or not all(type(x) is str and len(x) < 40 for x in t[1:]):
                raise WireError("malformed range")
            return range(int(t[1]), int(t[2]), int(t[3]))
        if tag == "E":
            return Ellipsis
        if tag == "H":
            return self.channel.resolve(t)
        raise WireError(f"unknown tag {tag[:10]!r} in message")

    @staticmethod
    def _float(t, i):
        if type(t[i]) is not str or len(t[i]) > 40:
            raise WireError("malformed float")
        try:
            return float.fromhex(t[i])
        except ValueError:
            raise WireError("malformed float") from None

    @staticmethod
    def _dtype(s):
        if type(s) is not str or len(s) > 24:
            raise WireError("malformed dtype")
        try:
            dt = np.dtype(s)
        except (TypeError, ValueError):
            raise WireError(f"unknown dtype {s!r}") from None
        if not _dtype_ok(dt):
            raise WireError(f"dtype {s!r} is not allowed")
        return dt

    @staticmethod
    def _buffer(bufs, index):
        if type(index) is not int or not 0 <= index < len(bufs):
            raise WireError("message refers to a missing buffer")
        return bufs[index]


# ---------------------------------------------------------------- framing


def pack(message: dict, buffers) -> bytes:
    head = json.dumps({"m": message, "b": [len(b) for b in buffers]}, separators=(",", ":"), allow_nan=False).encode()
    total = 4 + len(head) + sum(len(b) for b in buffers)
    if total > MAX_MESSAGE:
        raise WireError(f"message of {total} bytes is larger than the {MAX_MESSAGE} bytes allowed")
    return b"".join([_HEADER.pack(total, len(head)), head, *buffers])


def unpack(payload: bytes):
    """``payload`` is everything after the 8-byte length: 4-byte JSON length, JSON, buffers."""
    if len(payload) < 4:
        raise WireError("short message")
    (jlen,) = struct.unpack(">I", payload[:4])
    if jlen > len(payload) - 4:
        raise WireError("message JSON runs past its end")
    try:
        head = json.loads(payload[4 : 4 + jlen].decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise WireError("message is not valid JSON") from None
    if type(head) is not dict or type(head.get("m")) is not dict or type(head.get("b")) is not list:
        raise WireError("message has no body")
    sizes = head["b"]
    if not all(type(n) is int and n >= 0 for n in sizes) or 4 + jlen + sum(sizes) != len(payload):
        raise WireError("message buffers do not add up")
    view = memoryview(payload)
    buffers, at = [], 4 + jlen
    for n in sizes:
        buffers.append(view[at : at + n])
        at += n
    return head["m"], buffers


# ---------------------------------------------------------------- proxies

_LOCAL = ("_wire_channel", "_wire_id", "_wire_type", "_wire_callable")


class _Remote:
    __slots__ = _LOCAL

    def __init__(self, channel, hid, typename, is_callable):
        object.__setattr__(self, "_wire_channel", channel)
        object.__setattr__(self, "_wire_id", hid)
        object.__setattr__(self, "_wire_type", typename)
        object.__setattr__(self, "_wire_callable", is_callable)

    def _wire_ref(self, channel):
        if channel is not self._wire_channel:
            raise WireError("an object of another notebook run cannot be sent")
        return ["H", channel.peer, self._wire_id, self._wire_type, bool(self._wire_callable)]

    def _op(self, op, **fields):
        return self._wire_channel.request({"op": op, "h": self._wire_id, **fields})

    def __call__(self, *args, **kwargs):
        channel = self._wire_channel
        a, abufs = channel.codec.encode(list(args))
        k, kbufs = channel.codec.encode(kwargs)
        return channel.request({"op": "call", "h": self._wire_id, "args": a, "kwargs": k}, buffers=abufs + kbufs, shift=len(abufs))

    def __len__(self):
        n = self._op("len")
        if type(n) is not int or n < 0:
            raise TypeError(f"len() of a {self._wire_type} object did not give a whole number")
        return n

    def __iter__(self):
        it = self._op("iter")
        if not isinstance(it, _Remote):
            raise TypeError(f"a {self._wire_type} object is not iterable")
        while True:
            try:
                yield it._op("next")
            except StopIteration:
                return

    def __getitem__(self, key):
        channel = self._wire_channel
        tree, bufs = channel.codec.encode(key)
        return channel.request({"op": "getitem", "h": self._wire_id, "key": tree}, buffers=bufs)

    def __float__(self):
        out = self._op("float")
        if type(out) is not float:
            raise TypeError(f"float() of a {self._wire_type} object did not give a float")
        return out

    def __int__(self):
        out = self._op("int")
        if type(out) is not int:
            raise TypeError(f"int() of a {self._wire_type} object did not give an int")
        return out

    __index__ = __int__

    def __eq__(self, other):
        return self is other

    def __ne__(self, other):
        return self is not other

    def __hash__(self):
        return object.__hash__(self)


class NotebookObject(_Remote):
    """In the grader: an object that lives in the notebook's process (a student's function, their result).

    Calls, attribute reads, ``len``, iteration and indexing go to the notebook
    and come back as plain values or further handles. It cannot be used as
    true/false (``bool`` raises ``TypeError``) and ``==`` is identity, so a
    test never asks the notebook whether an answer is right.
    """

    __slots__ = ()

    _DUNDERS = frozenset({"__name__", "__qualname__", "__doc__", "__module__", "__array__"})

    def __getattr__(self, name):
        if name.startswith("__") and name.endswith("__") and name not in self._DUNDERS:
            raise AttributeError(name)
        return self._op("getattr", name=name)

    def __setattr__(self, name, value):
        raise AttributeError("objects from the notebook are read-only in the grader")

    def __bool__(self):
        raise TypeError(f"a {self._wire_type} object from the notebook cannot be used as true or false; return a bool, a number or an array")

    def __repr__(self):
        return f"<notebook {self._wire_type} object>"

    __str__ = __repr__


class GraderObject(_Remote):
    """In the notebook: an object the grader passed in (a map, a generator, a robot).

    Its methods run in the grader on the grader's own object. Attributes can
    be read (not ``__dunder__`` ones) but not set. ``isinstance`` sees the
    class of the same name in the notebook's process when there is one.
    """

    __slots__ = ()

    def __getattr__(self, name):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return self._op("getattr", name=name)

    def __setattr__(self, name, value):
        raise AttributeError(f"{self._wire_type} objects passed in by the grader are read-only")

    def __bool__(self):
        out = self._op("bool")
        return bool(out) if type(out) is bool else True

    def __repr__(self):
        out = self._op("repr")
        return out if type(out) is str else f"<{self._wire_type}>"

    __str__ = __repr__

    @property
    def __class__(self):
        module, _, qualname = self._wire_type.rpartition(":")
        cls = _library_class(module, qualname)
        return cls if cls is not None else GraderObject


# ---------------------------------------------------------------- channel


class Channel:
    """One end of the socket: sends requests, answers the other side's, keeps the objects it handed out.

    Parameters
    ----------
    sock : socket.socket
        A connected stream socket.
    side : str
        ``"grader"`` or ``"notebook"``.
    may_export : callable, optional
        ``may_export(obj) -> bool``; objects it refuses cannot be sent by
        reference (default: everything may be).
    """

    def __init__(self, sock, side: str, may_export=None):
        if side not in ("grader", "notebook"):
            raise ValueError(f"side must be 'grader' or 'notebook', got {side!r}")
        self.sock = sock
        self.side = side
        self.peer = "notebook" if side == "grader" else "grader"
        self.may_export = may_export
        self.codec = Codec(self)
        self.exports: dict[int, object] = {}
        self._export_ids: dict[int, int] = {}
        self._next_export = 1
        self._next_request = 1
        self.deadline: float | None = None
        self.closed: str | None = None
        self.timed_out = False
        self._raised: dict[int, BaseException] = {}
        self._next_token = 1
        self.depth = 0
        self.on_event = None
        self.names = None  # the notebook side: the namespace the grader may read with "names"

    # objects ------------------------------------------------------------
    def export(self, obj):
        if self.may_export is not None and not self.may_export(obj):
            raise TypeError(f"the grader does not pass {type(obj).__module__}.{type(obj).__qualname__} objects to notebooks")
        key = id(obj)
        hid = self._export_ids.get(key)
        if hid is None or self.exports.get(hid) is not obj:
            hid = self._next_export
            self._next_export += 1
            self.exports[hid] = obj
            self._export_ids[key] = hid
        typename = f"{type(obj).__module__}:{type(obj).__qualname__}"
        return ["H", self.side, hid, typename, callable(obj)]

    def resolve(self, t):
        if len(t) != 5 or t[1] not in ("grader", "notebook") or type(t[2]) is not int or type(t[3]) is not str or type(t[4]) is not bool:
            raise WireError("malformed handle")
        if t[1] == self.side:
            try:
                return self.exports[t[2]]
            except KeyError:
                raise WireError("message refers to an object this side never sent") from None
        cls = NotebookObject if self.side == "grader" else GraderObject
        return cls(self, t[2], t[3][:200], t[4])

    # sending and receiving ----------------------------------------------
    def send(self, message: dict, buffers=()):
        if self.closed:
            raise ChannelClosed(self.closed)
        data = pack(message, list(buffers))
        try:
            self.sock.sendall(data)
        except OSError as exc:
            self.closed = f"the other side closed the connection ({exc.__class__.__name__})"
            raise ChannelClosed(self.closed) from None

    def _read(self, n: int) -> bytes:
        chunks, got = [], 0
        while got < n:
            if self.deadline is not None:
                left = self.deadline - time.monotonic()
                ready = select.select([self.sock], [], [], left)[0] if left > 0 else []
                if not ready:  # a late answer would be out of step: the channel is finished
                    self.closed = "the notebook did not answer within the time limit"
                    self.timed_out = True
                    raise ChannelTimeout("time limit")
            try:
                chunk = self.sock.recv(min(n - got, 1 << 20))
            except OSError as exc:
                self.closed = f"connection lost ({exc.__class__.__name__})"
                raise ChannelClosed(self.closed) from None
            if not chunk:
                self.closed = "the other side closed the connection"
                raise ChannelClosed(self.closed)
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)

    def recv(self):
        if self.closed:
            raise ChannelClosed(self.closed)
        try:
            total, jlen = _HEADER.unpack(self._read(_HEADER.size))
            if total > MAX_MESSAGE or total < 4 or jlen > total - 4:
                raise WireError(
                    f"message of {total} bytes is larger than the {MAX_MESSAGE} bytes allowed" if total > MAX_MESSAGE else "malformed message length"
                )
            payload = struct.pack(">I", jlen) + self._read(total - 4)
            return unpack(payload)
        except WireError as exc:
            self.closed = f"bad message: {exc}"
            raise

    # requests -------------------------------------------------------------
    def request(self, message: dict, buffers=(), shift: int | None = None):
        """Send a request and wait for its reply, answering the other side's requests meanwhile."""
        if self.depth >= MAX_NESTED_REQUESTS:
            raise RecursionError("calls between the notebook and the grader nested too deeply")
        rid = self._next_request
        self._next_request += 1
        message = dict(message, id=rid)
        if shift is not None:
            message["split"] = shift
        self.send(message, buffers)
        self.depth += 1
        try:
            return self._wait(rid)
        except WireError as exc:
            self.closed = self.closed or f"bad message: {exc}"
            raise
        finally:
            self.depth -= 1

    def _wait(self, rid):
        while True:
            msg, bufs = self.recv()
            if msg.get("re") == rid:
                return self._reply_value(msg, bufs)
            if "op" in msg:
                self.serve(msg, bufs)
            elif "ev" in msg:
                if self.on_event is not None:
                    self.on_event(msg)
            else:
                raise WireError("unexpected message")

    def _reply_value(self, msg, bufs):
        if "ok" in msg:
            return self.codec.decode(msg["ok"], bufs)
        err = msg.get("err")
        if (
            type(err) is not list
            or len(err) != 4
            or type(err[0]) is not str
            or type(err[1]) is not str
            or type(err[2]) is not int
            or not (err[3] is None or type(err[3]) is int)
        ):
            raise WireError("malformed error reply")
        name, text, their_token, echo = err[0][:100], err[1][:2000], err[2], err[3]
        if echo is not None and echo in self._raised:
            # an exception this side raised, passed back out unchanged (a budget that ends a robot run)
            raise self._raised[echo]
        exc_type = SAFE_EXCEPTIONS.get(name)
        if exc_type is StopIteration:
            raise StopIteration
        if exc_type is KeyError:
            exc = KeyError(text)
        elif exc_type is not None:
            exc = exc_type(text)
        else:
            exc = NotebookError(f"{name}: {text}" if self.side == "grader" else text)
        exc._wire_token = (id(self), their_token)
        raise exc

    def serve(self, msg, bufs):
        rid = msg.get("id")
        try:
            value = self._handle(msg, bufs)
            tree, out = self.codec.encode(value)
            reply, rbufs = {"re": rid, "ok": tree}, out
        except (ChannelClosed, ChannelTimeout, WireError):
            raise
        except BaseException as exc:  # the error goes back to the caller, whatever it is
            if isinstance(exc, KeyboardInterrupt) and self.side == "grader":
                raise
            token = self._next_token
            self._next_token += 1
            self._raised[token] = exc
            if len(self._raised) > 1000:
                self._raised.pop(next(iter(self._raised)))
            mark = getattr(exc, "_wire_token", None)
            echo = mark[1] if type(mark) is tuple and len(mark) == 2 and mark[0] == id(self) and type(mark[1]) is int else None
            reply, rbufs = {"re": rid, "err": [type(exc).__name__, _message(exc), token, echo]}, []
        try:
            self.send(reply, rbufs)
        except WireError as exc:  # the result was too large to send
            self.send({"re": rid, "err": ["ValueError", str(exc), 0, None]}, [])

    def _handle(self, msg, bufs):
        op = msg.get("op")
        if op == "names" and self.side == "notebook":
            wanted = msg.get("names")
            if type(wanted) is not list:
                raise WireError("malformed names request")
            ns = self.names or {}
            out = {}
            for name in wanted:
                if type(name) is str and name in ns:
                    out[name] = ns[name]
            return out
        hid = msg.get("h")
        if type(hid) is not int or hid not in self.exports:
            raise WireError("request for an object this side never sent")
        obj = self.exports[hid]
        if op == "call":
            split = msg.get("split")
            if type(split) is not int or not 0 <= split <= len(bufs):
                raise WireError("malformed call")
            args = self.codec.decode(msg.get("args"), bufs[:split])
            kwargs = self.codec.decode(msg.get("kwargs"), bufs[split:])
            if type(args) is not list or type(kwargs) is not dict or not all(type(k) is str for k in kwargs):
                raise WireError("malformed call arguments")
            if not callable(obj):
                raise TypeError(f"'{type(obj).__name__}' object is not callable")
            return obj(*args, **kwargs)
        if op == "getattr":
            name = msg.get("name")
            if type(name) is not str:
                raise WireError("malformed attribute name")
            if self.side == "grader" and name.startswith("__") and name.endswith("__"):
                raise AttributeError(f"{name} of objects passed in by the grader cannot be read")
            return getattr(obj, name)
        if op == "len":
            return len(obj)
        if op == "iter":
            it = iter(obj)
            if self.side == "grader":  # an iterator over a grader object: its items pass the policy one by one
                hid2 = self._next_export
                self._next_export += 1
                self.exports[hid2] = it
                return _Handle(["H", self.side, hid2, f"{type(it).__module__}:{type(it).__qualname__}", False])
            return it
        if op == "next":
            return next(obj)
        if op == "getitem":
            return obj[self.codec.decode(msg.get("key"), bufs)]
        if op == "float":
            return float(obj)
        if op == "int":
            return int(obj)
        if op == "bool" and self.side == "grader":
            return bool(obj)
        if op == "repr" and self.side == "grader":
            return repr(obj)[:10000]
        raise WireError(f"unknown request {str(op)[:20]!r}")

    def serve_forever(self):
        """The notebook side: answer requests until the grader says bye or goes away."""
        while True:
            try:
                msg, bufs = self.recv()
            except ChannelClosed:
                return
            if msg.get("op") == "bye":
                return
            if "op" in msg:
                self.serve(msg, bufs)


class _Handle:
    """An already-built handle tree (returned by ``iter`` on the grader side)."""

    __slots__ = ("tree",)

    def __init__(self, tree):
        self.tree = tree

    def _wire_ref(self, channel):
        return self.tree


def _message(exc) -> str:
    try:
        text = str(exc)
    except Exception:  # a student's __str__ may raise
        text = ""
    if isinstance(exc, KeyError) and exc.args:
        try:
            text = str(exc.args[0])
        except Exception:
            text = ""
    return text[:2000]


def socketpair():
    """A connected pair of stream sockets (parent end, child end); the child end is inheritable."""
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    os.set_inheritable(b.fileno(), True)
    return a, b
