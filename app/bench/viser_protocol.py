"""A minimal viser client: a real websocket peer that speaks viser's protocol (no browser).

It connects the way the browser does (subprotocol ``viser-v<version>``), keeps reading
what the server sends (decoding viser's wire format: two 8-byte little-endian sizes, then
a zstd-compressed msgpack window of messages), and sends client->server messages (GUI
updates, scene-node drags, gizmo moves) encoded as the browser encodes them (msgpack of the
message's dict). The tests drive the server with it and `bench load` connects many.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence

import msgspec
import viser
import websockets.exceptions
import websockets.sync.client
import zstandard
from viser import _messages

WindowListener = Callable[[float, list[dict]], None]
"""Called with the arrival time (time.monotonic) and the messages of each frame."""


def decode_window(frame: bytes) -> list[dict]:
    """The messages of one server->client websocket frame."""
    inner_size = int.from_bytes(frame[:8], "little")
    compressed_size = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(
        frame[16 : 16 + compressed_size], max_output_size=inner_size
    )
    return list(msgspec.msgpack.decode(inner)["messages"])


class SharedDecoder:
    """Decodes each distinct frame once for all the clients of one process.

    The server encodes a window once and sends the same bytes to every client
    (`app.web.fanout`), so N clients in one process would decode the same frame N times. A
    browser decodes on its student's laptop; `bench load`'s clients share the server's
    machine, and their decoding is the benchmark's own cost, not the lecture hall's: decoded
    once, it takes less of the cores the server needs. The decoded messages are shared:
    read them, do not change them."""

    FRAMES = 8
    """Distinct frames kept (ours: a few windows in flight to slow clients; more is memory)."""

    def __init__(self) -> None:
        self._frames: OrderedDict[bytes, list[dict]] = OrderedDict()
        self._lock = threading.Lock()

    def __call__(self, frame: bytes) -> list[dict]:
        with self._lock:
            messages = self._frames.get(frame)
        if messages is None:
            messages = decode_window(frame)
            with self._lock:
                self._frames[frame] = messages
                while len(self._frames) > self.FRAMES:
                    self._frames.popitem(last=False)
        return messages


def is_pose_update(messages: Sequence[dict]) -> bool:
    """Whether a frame moves the scene's bodies (mjviser sets the batched meshes' poses)."""
    return any(
        m.get("type") == "SceneNodeUpdateMessage" and "batched_positions" in m.get("updates", {})
        for m in messages
    )


class ViserClient:
    """One connection. ``keep_messages`` keeps every decoded message in `messages` (tests
    read them); ``on_window`` sees each frame with the time it arrived, taken before it is
    decoded (a long benchmark keeps only what it measures); ``decode`` turns a frame into its
    messages (`decode_window`, or a `SharedDecoder` for many clients in one process)."""

    def __init__(
        self,
        port: int,
        keep_messages: bool = True,
        on_window: WindowListener | None = None,
        decode: Callable[[bytes], list[dict]] = decode_window,
    ) -> None:
        self.ws = websockets.sync.client.connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
        )
        self.received = 0
        self.messages: list[dict] = []
        self.keep_messages = keep_messages
        self.on_window = on_window
        self.decode = decode
        self.closed_by_server = threading.Event()
        self.read_error: BaseException | None = None
        self._closing = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        # Browsers report their camera first; viser counts a client as connected from then.
        self.send(
            _messages.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0),
                position=(3.0, 0.0, 1.5),
                fov=1.0,
                near=0.01,
                far=100.0,
                image_height=480,
                image_width=640,
                look_at=(0.0, 0.0, 1.0),
                up_direction=(0.0, 0.0, 1.0),
            )
        )

    def _read(self) -> None:
        try:
            for frame in self.ws:
                arrived = time.monotonic()
                self.received += 1
                if isinstance(frame, bytes):
                    messages = self.decode(frame)
                    if self.keep_messages:
                        self.messages.extend(messages)
                    if self.on_window is not None:
                        self.on_window(arrived, messages)
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as error:  # a frame we cannot decode: the measurement must say so
            self.read_error = error
        if not self._closing:
            self.closed_by_server.set()

    def send(self, message: _messages.Message) -> None:
        self.send_raw(msgspec.msgpack.encode(message.as_serializable_dict()))

    def send_raw(self, data: bytes | str) -> None:
        """Anything on the wire, as it is (malformed-frame tests)."""
        self.ws.send(data)

    def set_gui_value(self, handle: object, value: object) -> None:
        self.set_gui_value_of(handle._impl.uuid, value)  # type: ignore[attr-defined]

    def set_gui_value_of(self, uuid: str, value: object) -> None:
        """A GUI widget's new value, by the widget's id (another process knows only that)."""
        self.send(_messages.GuiUpdateMessage(uuid, {"value": value}))

    def click(self, button: object) -> None:
        self.set_gui_value(button, True)

    def drag(self, node_name: str, instance: int | None, phase: str, start, end) -> None:
        self.send(
            _messages.SceneNodeDragMessage(
                phase=phase,
                name=node_name,
                instance_index=instance,
                start_position=tuple(start),
                start_screen_pos=(0.0, 0.0),
                end_position=tuple(end),
                end_screen_pos=(0.0, 0.0),
                button="left",
                modifier=None,
            )
        )

    def of_type(self, name: str) -> list[dict]:
        """Messages received so far of viser type ``name`` (e.g. "NotificationMessage")."""
        return [m for m in list(self.messages) if m.get("type") == name]

    def close(self) -> None:
        self._closing = True
        self.ws.close()
        self._reader.join(timeout=5.0)


def move_gizmo(client: ViserClient, name: str, position, wxyz=(1.0, 0.0, 0.0, 0.0)) -> None:
    """What the browser sends while the user drags a transform gizmo."""
    client.send(
        _messages.TransformControlsUpdateMessage(
            name=name, wxyz=tuple(wxyz), position=tuple(position)
        )
    )
