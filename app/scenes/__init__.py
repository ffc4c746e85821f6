"""The scenes the demo offers, by name. Later scenes register here."""

from __future__ import annotations

from app.scenes.base import Scene
from app.scenes.catch import CatchScene
from app.scenes.contact import ContactScene
from app.scenes.reach import ReachScene

SCENES: dict[str, type[Scene]] = {
    scene.name: scene for scene in (ReachScene, CatchScene, ContactScene)
}
