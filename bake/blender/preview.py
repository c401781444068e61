"""Preview Baked Bounce: the scene's render settings changed so that a render shows the baked
bounce lights instead of the renderer's own bounce, which would add the same light a second
time, and put back when the preview is switched off.

What it changes (PREVIEW), each only where the running Blender has the setting:
  * Cycles' diffuse bounces to 0: the baked lights carry the sun's diffuse bounce;
  * EEVEE's ray tracing off: its screen-space bounce light (EEVEE then lights diffuse
    surfaces from its light probes only; volume probes baked by hand still add theirs);
  * EEVEE's shadow pool to at least 1,024 MB, the largest Blender 4.2 offers: with a new
    file's 512 MB the shadows of a few hundred bounce lights do not fit. On the outdoor
    level (677 shadowed lights) EEVEE's shadows took away 3.7% of the light at 64 px where
    Cycles' took 6.5%, 6.3% with 1,024 MB; at 192 px 1.4% and 2.8% against 6.6%: a larger
    image needs more pages than even this pool holds (benchmarks/eevee_shadows.py,
    docs/levels.md).
The user's values are kept in the scene (SceneSettings.preview_saved, JSON), so a file saved
with the preview on gets them back when it is switched off after reopening. A setting the
user changed while the preview was on keeps the user's new value.
"""

from __future__ import annotations

import json

PREVIEW = (("cycles", "diffuse_bounces", 0), ("eevee", "use_raytracing", False),
           ("eevee", "shadow_pool_size", "1024"))
"""(owner on the scene, attribute, the preview's value)."""
_POOL_MB_LEAST = 1024


def _owner(scene, name: str):
    return getattr(scene, name, None)


def _preview_value(owner, attribute: str, value):
    """The value the preview sets: a larger shadow pool the user chose is kept."""
    if attribute == "shadow_pool_size" and int(getattr(owner, attribute)) >= _POOL_MB_LEAST:
        return getattr(owner, attribute)
    return value


def switch_on(scene) -> list[str]:
    """Set the preview's render settings, keeping the user's in the scene; the settings
    changed, as 'owner.attribute'. Switching on twice keeps the first values kept."""
    settings = scene.indirect_spotlights
    if settings.preview_saved:
        return []
    saved, changed = {}, []
    for owner_name, attribute, value in PREVIEW:
        owner = _owner(scene, owner_name)
        if owner is None or not hasattr(owner, attribute):
            continue
        value = _preview_value(owner, attribute, value)
        saved[f"{owner_name}.{attribute}"] = [getattr(owner, attribute), value]
        if getattr(owner, attribute) != value:
            setattr(owner, attribute, value)
            changed.append(f"{owner_name}.{attribute}")
    settings.preview_saved = json.dumps(saved)
    return changed


def switch_off(scene) -> list[str]:
    """Put back the user's values of what the preview set and nobody changed since; the
    settings put back."""
    settings = scene.indirect_spotlights
    saved = json.loads(settings.preview_saved) if settings.preview_saved else {}
    restored = []
    for key, (users, previewed) in saved.items():
        owner_name, attribute = key.split(".", 1)
        owner = _owner(scene, owner_name)
        if owner is None or not hasattr(owner, attribute):
            continue
        if getattr(owner, attribute) == previewed and previewed != users:
            setattr(owner, attribute, users)
            restored.append(key)
    settings.preview_saved = ""
    return restored
