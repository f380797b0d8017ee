"""One plugin loader for every Nav2 plugin kind, as pluginlib's ClassLoader.

A :class:`ClassLoader` knows the plugin types of one base class (``nav2_core::Controller``,
``nav2_costmap_2d::Layer``, ...). ``load(type_name, where)`` answers with one policy:

* a type navlab implements gives its factory;
* a known Nav2 type navlab does not implement (MPPI, DWB, Smac, ...) gives the nearest one we
  have, or nothing ("left out"), with a warning that says so;
* anything else is a :class:`PluginError` naming the place (file, line, parameter), the type and
  the known types.

Type names are written ``package::Class``; ``package/Class`` (Nav2's Humble-era spelling) is the
same type.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Any, Callable, Generic, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


class PluginError(ValueError):
    """A plugin type that is neither provided nor a known Nav2 type."""


@dataclass
class LoadedPlugin(Generic[F]):
    """What :meth:`ClassLoader.load` answers: the type asked for, the one that runs (``None``:
    left out), its factory, and a warning when it is a stand-in."""

    requested: str
    provided: str | None
    factory: F | None
    warning: str = ""

    @property
    def stand_in(self) -> bool:
        return self.requested != self.provided


def canonical(type_name: str) -> str:
    """``nav2_navfn_planner/NavfnPlanner`` → ``nav2_navfn_planner::NavfnPlanner``."""
    return str(type_name).strip().replace("/", "::")


@dataclass
class ClassLoader(Generic[F]):
    """The plugin types of one base class (``base_class``, e.g. ``nav2_core::Controller``)."""

    base_class: str
    kind: str  # in words, for messages: "controller", "costmap layer"
    _provided: dict[str, F] = field(default_factory=dict)
    _stand_ins: dict[str, str | None] = field(default_factory=dict)

    def register(self, type_name: str, factory: F) -> F:
        """Provide ``type_name`` (``package::Class``) through ``factory``."""
        self._provided[canonical(type_name)] = factory
        return factory

    def stand_in(self, type_name: str, replacement: str | None) -> None:
        """A Nav2 type navlab does not implement: ``replacement`` runs in its place (``None``:
        the plugin is left out)."""
        if replacement is not None and canonical(replacement) not in self._provided:
            raise KeyError(f"stand-in {replacement!r} for {type_name!r} is not registered")
        self._stand_ins[canonical(type_name)] = canonical(replacement) if replacement else None

    def declared_classes(self) -> list[str]:
        """The types navlab provides (pluginlib's ``getDeclaredClasses``), sorted."""
        return sorted(self._provided)

    def known_classes(self) -> list[str]:
        """Provided types and the Nav2 types that are stood in for or left out."""
        return sorted({*self._provided, *self._stand_ins})

    def load(self, type_name: str, where: str) -> LoadedPlugin[F]:
        """The factory for ``type_name``, under the loader's one policy (see the module doc).

        ``where`` names the place for messages: ``nav2_params.yaml:42: controller_server.FollowPath.plugin``."""
        name = canonical(type_name)
        if name in self._provided:
            return LoadedPlugin(name, name, self._provided[name])
        if name in self._stand_ins:
            replacement = self._stand_ins[name]
            if replacement is None:
                return LoadedPlugin(name, None, None, f"{where}: {name} is not available in navlab; "
                                                      f"this {self.kind} is left out")
            return LoadedPlugin(name, replacement, self._provided[replacement],
                                f"{where}: {name} is not available in navlab; {replacement} runs in "
                                f"its place with its defaults")
        close = difflib.get_close_matches(name, self.known_classes(), n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise PluginError(f"{where}: unknown {self.kind} plugin type '{type_name}'{hint}; "
                          f"navlab provides {', '.join(self.declared_classes())}"
                          + (f" and stands in for {', '.join(sorted(self._stand_ins))}" if self._stand_ins else ""))
