"""Blender properties made from the table of settings (bake/core/setting_table.py): the same
default, range, choices, label and tooltip the core validates and the command line offers."""

from __future__ import annotations

from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from ..bake.core import setting_table

_INT_MAX = 2**31 - 1  # Blender's IntProperty is a C int


def enum_items(entry: setting_table.Setting) -> list[tuple[str, str, str]]:
    return [(choice.value, choice.label, choice.tooltip) for choice in entry.choices]


def table_property(name: str, **extra):
    """The Blender property of the table's setting `name`; extra: update, options, get, set
    and any argument that overrides the table's (e.g. default for a record)."""
    entry = setting_table.setting(name)
    common = {"name": entry.label, "description": entry.tooltip} | extra
    if entry.choices:
        return EnumProperty(items=enum_items(entry), **({"default": entry.default} | common))
    if isinstance(entry.default, bool):
        return BoolProperty(**({"default": entry.default} | common))
    limits = {}
    if entry.low is not None:
        limits["min"] = entry.low
    if entry.high is not None:
        limits["max"] = entry.high
    if entry.soft_high is not None:
        limits["soft_max"] = entry.soft_high
    if isinstance(entry.default, int):
        limits.setdefault("max", _INT_MAX)
        return IntProperty(**({"default": entry.default} | limits | common))
    if entry.unit == "m":
        limits["unit"] = "LENGTH"
    elif entry.unit == "factor":
        limits["subtype"] = "FACTOR"
    return FloatProperty(**({"default": entry.default} | limits | common))
