"""The scene in the browser: the MuJoCo model as viser meshes, the scene's panel, and mouse
perturbation.

mjviser converts the MuJoCo model to batched viser meshes and updates their poses; every
moving body's meshes accept a left-drag, which becomes a spring from the grabbed point to
the pointer. The scene's panel (`app.web.panel`) is built from the scene's parameter table
and overlays; a scene with a side-by-side comparison gets its view (`app.web.side_by_side`).
What it shows comes as data (`app.runtime.frames.Poses`, read where the task lives).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser
from mjviser import ViserMujocoScene

from app.core.scene import Scene
from app.core.side_by_side import SideBySide
from app.core.task import Task
from app.registry import SIDE_BY_SIDE
from app.runtime import commands as cmd
from app.runtime.frames import Poses
from app.web.event_loop import LoopCalls
from app.web.panel import ScenePanel, Submit
from app.web.presenter import WATCHING, PresenterAccess
from app.web.side_by_side import SideBySideView


class SceneView:
    """The shown scene's meshes, perturbation spring and panel (rebuilt per scene)."""

    def __init__(
        self,
        server: viser.ViserServer,
        loop: LoopCalls,
        access: PresenterAccess,
        send: Callable[[cmd.Command], None],
        submit: Submit,
        clock: Callable[[], float],
        comparison_result: Callable[[], SideBySide | str],
    ) -> None:
        """``send`` hands a command to the simulation (a ValueError if it cannot go);
        ``submit`` builds one from a user's input (`app.web.panel.Submit`);
        ``comparison_result`` is the shown scene's latest side-by-side result."""
        self.server, self.loop, self.access = server, loop, access
        self._send, self._submit, self.clock = send, submit, clock
        self.comparison_result = comparison_result
        self.mj_scene: ViserMujocoScene | None = None
        self.panel: ScenePanel | None = None
        self.side_by_side: SideBySideView | None = None
        self._spring_line: viser.LineSegmentsHandle | None = None
        self.panel_order: float | None = None
        """Where the scene's folder goes among the page's top-level folders (viser's order)."""
        self._retired: list[viser.GuiFolderHandle] = []
        """The previous scene's folders, hidden and no longer updated, removed at the next
        switch. Why not at once: viser's client (1.1.1, MessageHandler.tsx) applies a
        batch's GUI updates after the whole batch but its removals as they come, so an
        update still queued when its component's removal arrives finds the component gone
        ("Tried to update non-existent component": 34 console errors in three switches in
        headless Chromium before). A batch is what came since the browser's last drawn
        frame; one scene later every browser has drawn many."""

    def show(self, scene: Scene, task: Task) -> None:
        """(Re)build the 3-D scene and the scene's panel from ``task`` (the live one, or one
        built for its description: `app.runtime.worker.WorkerLink.scene_task`) (on the loop,
        in one message); the previous panel is retired (`_retired`)."""
        self.server.scene.reset()
        for folder in self._retired:
            folder.remove()
        self._retired = []
        if self.panel is not None:
            self._retired.append(self.panel.retire())
        if self.side_by_side is not None:
            self._retired.append(self.side_by_side.retire())
            self.side_by_side = None
        self.mj_scene = ViserMujocoScene(self.server, task.sim.model, num_envs=1)
        self.mj_scene.camera_tracking_enabled = False
        self._make_bodies_draggable(self.mj_scene)
        self._spring_line = self.server.scene.add_line_segments(
            "/perturbation/spring",
            points=np.zeros((1, 2, 3)),
            colors=(255, 80, 40),
            thickness=0.006,
            visible=False,
        )
        self.panel = ScenePanel(
            self.server, scene, task, self._submit, self.loop.notify, order=self.panel_order
        )
        comparison = SIDE_BY_SIDE.get(scene.name)
        if comparison is not None:
            self.side_by_side = SideBySideView(
                self.server, comparison, scene.name, task, self.clock, self._submit,
                self.comparison_result,
            )  # fmt: skip
        self.mj_scene.update_from_mjdata(task.sim.data)

    def close(self) -> None:
        """End the side-by-side view's playback (before the server stops; not on the loop)."""
        if self.side_by_side is not None:
            self.side_by_side.close()

    def _make_bodies_draggable(self, mj_scene: ViserMujocoScene) -> None:
        # mjviser keeps one batched mesh per distinct body geometry; instance i is body_ids[i].
        for group in mj_scene._mesh_groups:
            body_ids = [int(b) for b in group.body_ids]

            @group.handle.on_drag("left")
            async def _(event, body_ids=body_ids) -> None:
                if not self.access.may_drive(event.client_id):
                    if event.phase == "start":
                        self.loop.notify(event.client, "Watching", WATCHING)
                    return
                try:
                    if event.phase == "start":
                        index = (event.instance_index or 0) % len(body_ids)
                        self._send(
                            cmd.Grab(body_ids[index], tuple(event.start_position), event.client_id)
                        )
                    elif event.phase == "update":
                        self._send(cmd.DragTo(tuple(event.end_position)))
                    else:
                        self._send(cmd.Release(client_id=event.client_id))
                except ValueError as error:
                    self.loop.notify(event.client, "Invalid drag", str(error))

    def show_poses(self, poses: Poses) -> None:
        """The bodies' poses and the spring (on the loop)."""
        mj_scene, spring_line = self.mj_scene, self._spring_line
        assert mj_scene is not None and spring_line is not None
        mj_scene.update_from_arrays(poses.xpos, poses.xmat, *poses.mocap)
        if poses.spring is not None:
            spring_line.points = poses.spring
        spring_line.visible = poses.spring is not None
