"""Blackboard with BehaviorTree.CPP semantics.

* Keys starting with ``@`` always address the root blackboard.
* A SubTree gets a child blackboard: explicit remaps (inner → outer key) forward reads, writes
  and entry creation to the parent; with ``autoremap`` every key not found locally is looked up
  (and created) in the parent, except private keys that start with ``_``.
* Every entry keeps a ``sequence_id`` that grows on each write (used by WasEntryUpdated and
  SkipUnlessUpdated).
"""

from __future__ import annotations

from typing import Any, Iterator

_MISSING = object()


class Entry:
    """One blackboard value. ``sequence_id`` counts the writes (0 before the first)."""

    __slots__ = ("value", "sequence_id", "stamp_ns", "type")

    def __init__(self, value: Any = None, typ: type | None = None):
        self.value = value
        self.sequence_id = 0
        self.stamp_ns = 0
        self.type = typ


class Blackboard:
    """Key/value store shared by the nodes of one (sub)tree."""

    __slots__ = ("_entries", "parent", "_remap", "autoremap", "name", "clock")

    def __init__(self, parent: "Blackboard | None" = None, autoremap: bool = False,
                 name: str = ""):
        self._entries: dict[str, Entry] = {}
        self.parent = parent
        self._remap: dict[str, str] = {}
        self.autoremap = autoremap
        self.name = name
        self.clock = parent.clock if parent is not None else None

    @classmethod
    def create(cls, parent: "Blackboard | None" = None) -> "Blackboard":
        """BT.CPP ``Blackboard::create``."""
        return cls(parent)

    # --- structure ------------------------------------------------------------------------
    def root(self) -> "Blackboard":
        bb = self
        while bb.parent is not None:
            bb = bb.parent
        return bb

    def add_subtree_remapping(self, internal: str, external: str) -> None:
        """Forward ``internal`` (this blackboard) to ``external`` (the parent's key)."""
        self._remap[internal] = external

    @property
    def remappings(self) -> dict[str, str]:
        return dict(self._remap)

    # --- entries --------------------------------------------------------------------------
    def get_entry(self, key: str) -> Entry | None:
        """The entry behind ``key`` after ``@``, remapping and autoremap; None if absent."""
        if key[:1] == "@":
            return self.root()._entries.get(key[1:])
        e = self._entries.get(key)
        if e is not None:
            return e
        if self.parent is not None:
            ext = self._remap.get(key)
            if ext is not None:
                return self.parent.get_entry(ext)
            if self.autoremap and key[:1] != "_":
                return self.parent.get_entry(key)
        return None

    def resolve(self, key: str) -> tuple["Blackboard", str]:
        """The blackboard and key where ``key`` lives after ``@``, remapping and autoremap
        (where ``create_entry`` would put it)."""
        bb = self
        while True:
            if key[:1] == "@":
                return bb.root(), key[1:]
            if key in bb._entries or bb.parent is None:
                return bb, key
            ext = bb._remap.get(key)
            if ext is not None:
                bb, key = bb.parent, ext
            elif bb.autoremap and key[:1] != "_":
                bb = bb.parent
            else:
                return bb, key

    def create_entry(self, key: str, typ: type | None = None) -> Entry:
        """Create (or return) the entry where ``key`` lives after remapping."""
        if key[:1] == "@":
            return self.root().create_entry(key[1:], typ)
        e = self._entries.get(key)
        if e is not None:
            return e
        if self.parent is not None:
            ext = self._remap.get(key)
            if ext is not None:
                return self.parent.create_entry(ext, typ)
            if self.autoremap and key[:1] != "_":
                return self.parent.create_entry(key, typ)
        e = self._entries[key] = Entry(None, typ)
        return e

    def set(self, key: str, value: Any) -> None:
        """Write ``value`` (creating the entry) and bump its sequence id."""
        e = self.get_entry(key)
        if e is None:
            e = self.create_entry(key)
        e.value = value
        e.sequence_id += 1
        if self.clock is not None:
            e.stamp_ns = self.clock()

    def set_local(self, key: str, value: Any) -> None:
        """Write into this blackboard itself, bypassing remapping (SubTree literals)."""
        e = self._entries.get(key)
        if e is None:
            e = self._entries[key] = Entry()
        e.value = value
        e.sequence_id += 1

    def get(self, key: str, default: Any = _MISSING) -> Any:
        """The value of ``key``; ``default`` if given and absent, else KeyError."""
        e = self.get_entry(key)
        if e is None or e.sequence_id == 0 and e.value is None:
            if default is _MISSING:
                raise KeyError(key)
            return default
        return e.value

    def contains(self, key: str) -> bool:
        e = self.get_entry(key)
        return e is not None and not (e.sequence_id == 0 and e.value is None)

    def unset(self, key: str) -> bool:
        """Remove ``key`` where it lives; True if something was removed."""
        if key[:1] == "@":
            return self.root().unset(key[1:])
        if key in self._entries:
            del self._entries[key]
            return True
        if self.parent is not None:
            ext = self._remap.get(key)
            if ext is not None:
                return self.parent.unset(ext)
            if self.autoremap and key[:1] != "_":
                return self.parent.unset(key)
        return False

    def keys(self) -> list[str]:
        """Keys stored in this blackboard itself (not the parent's)."""
        return list(self._entries)

    def items(self) -> Iterator[tuple[str, Entry]]:
        return iter(list(self._entries.items()))

    def to_dict(self) -> dict[str, Any]:
        return {k: e.value for k, e in self._entries.items()}

    def __getitem__(self, key: str) -> Any:
        return self.get(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self.set(key, value)

    def __contains__(self, key: str) -> bool:
        return self.contains(key)

    def __repr__(self) -> str:
        return f"Blackboard({self.name!r}, {self.to_dict()!r})"


class BlackboardEnv:
    """Environment for core.bt.script programs: blackboard access plus scripting enums."""

    __slots__ = ("bb", "enums")

    def __init__(self, bb: Blackboard, enums: dict[str, int] | None = None):
        self.bb = bb
        self.enums = enums if enums is not None else {}

    def get(self, key: str) -> Any:
        """The entry's value; an entry that exists without a value (a port remapped to a key
        nobody wrote yet) gives None, as BT.CPP's scripts see an empty Any."""
        e = self.bb.get_entry(key)
        if e is None:
            raise KeyError(key)
        return e.value

    def set(self, key: str, value: Any) -> None:
        self.bb.set(key, value)

    def contains(self, key: str) -> bool:
        return self.bb.get_entry(key) is not None
