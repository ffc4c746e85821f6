"""The Record button: the live scene as an MP4 that the presser downloads.

A press becomes a command (`app.runtime.commands.Record`) through the server's checks (a
watcher is refused); the recording itself runs where the simulation runs
(`app.runtime.live_recording`), which says when it started and sends the finished file;
this control shows that and sends the file to the client who started it.
"""

from __future__ import annotations

import viser

from app.runtime import commands as cmd
from app.runtime.live_recording import FinishedRecording
from app.web.panel import Submit


class RecordControl:
    """The Record button and its status line."""

    def __init__(self, gui: viser.GuiApi, server: viser.ViserServer, submit: Submit) -> None:
        self.server = server
        self.button = gui.add_button("Record", icon=viser.Icon.VIDEO)
        self.status = gui.add_markdown("Record the live scene as an MP4 download.")
        self.recording = False
        """Whether a recording runs (as the simulation last said)."""
        self.last_recording = b""

        @self.button.on_click
        async def _(event: viser.GuiEvent) -> None:
            submit(event, lambda: cmd.Record(event.client_id))

    def show_started(self) -> None:
        """(On the loop.)"""
        self.recording = True
        self.button.label = "Stop recording"
        self.status.content = "Recording… press again to stop and download."

    def show_finished(self, finished: FinishedRecording) -> None:
        """(On the loop.) The file goes to the client who started it, if still here."""
        self.recording = False
        self.last_recording = finished.mp4
        self.button.label = "Record"
        self.status.content = f"Last recording: {finished.seconds:.1f} s."
        client = self.server.get_clients().get(finished.client_id)
        if finished.mp4 and client is not None:
            client.send_file_download(finished.file_name, finished.mp4)
