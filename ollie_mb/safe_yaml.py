"""Strict, bounded YAML reading for the files and values the user writes.

:func:`load` is ``yaml.safe_load`` with three guards, each an input error
(:class:`~ollie_mb.errors.InputError`) naming the file and the line:

- a mapping that repeats a key (YAML keeps the later value silently);
- an integer outside ``|n| < 2**63`` (thousands of digits would be accepted by
  YAML and then used as, say, a knot count);
- alias expansion ("billion laughs"): the document, with every alias expanded,
  may hold at most :data:`MAX_NODES` nodes (counted while composing, so a tiny
  file cannot make the later walks over it take exponential time).

The module knows YAML only; what the values mean is the schema's business.
"""

from __future__ import annotations

import functools

import yaml
from yaml.composer import Composer
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from .errors import InputError

MAX_INT = 2**63  # integers must satisfy |n| < MAX_INT
MAX_NODES = 100_000  # nodes of the document with every alias expanded


class YAMLInputError(InputError):
    """A YAML text that parses but may not be used (duplicate key, huge integer, alias bomb)."""


def _where(source: str, node) -> str:
    mark = getattr(node, "start_mark", None)
    return f"{source}: line {mark.line + 1}" if mark is not None else source


def _count(node, memo: dict) -> int:
    """Nodes under ``node`` with aliases expanded (memoized: shared nodes are counted once per use, cheaply)."""
    key = id(node)
    if key in memo:
        return memo[key]
    memo[key] = 1  # a recursive alias counts once; PyYAML rejects what it cannot build
    if isinstance(node, SequenceNode):
        n = 1 + sum(_count(c, memo) for c in node.value)
    elif isinstance(node, MappingNode):
        n = 1 + sum(_count(k, memo) + _count(v, memo) for k, v in node.value)
    else:
        n = 1
    memo[key] = n
    return n


class StrictLoader(yaml.SafeLoader):
    """``SafeLoader`` that refuses duplicate keys, huge integers and alias bombs."""

    source = "<text>"

    def compose_document(self):
        node = Composer.compose_document(self)
        if node is not None:
            total = _count(node, {})
            if total > MAX_NODES:
                raise YAMLInputError(
                    f"{self.source}: the document expands to {total} values through YAML aliases (*name); "
                    f"expected at most {MAX_NODES}")
        return node

    def construct_mapping(self, node, deep=False):
        if isinstance(node, MappingNode):
            self.flatten_mapping(node)
            seen: dict = {}
            for key_node, _ in node.value:
                if not isinstance(key_node, ScalarNode) or getattr(key_node, "_merged", False):
                    continue  # keys a merge (<<: *base) brings in may be overridden
                key = self.construct_object(key_node, deep=deep)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue
                if first is not None:
                    raise YAMLInputError(
                        f"{_where(self.source, key_node)}: the key '{key}' appears twice in one mapping "
                        f"(first at line {first.start_mark.line + 1}); YAML would keep only the later value. "
                        f"Expected each key once")
                seen[key] = key_node
        return super().construct_mapping(node, deep=deep)

    def flatten_mapping(self, node):
        # mark the keys a merge brings in, so that overriding them is not a duplicate
        before = list(node.value)
        super().flatten_mapping(node)
        own = {id(k) for k, _ in before}
        for k, _ in node.value:
            if id(k) not in own:
                try:
                    k._merged = True
                except AttributeError:
                    pass

    def construct_yaml_int(self, node):
        text = str(node.value).replace("_", "").lstrip("+-")
        if len(text) > 25:  # cheaper than converting thousands of digits
            raise YAMLInputError(
                f"{_where(self.source, node)}: the integer {node.value[:20]}... has {len(text)} digits; "
                f"expected an integer of magnitude below 2**63")
        value = super().construct_yaml_int(node)
        if abs(value) >= MAX_INT:
            raise YAMLInputError(f"{_where(self.source, node)}: the integer {node.value} is too large; "
                                 f"expected an integer of magnitude below 2**63")
        return value


StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)


def load(text: str, source: str = "<text>"):
    """``yaml.safe_load(text)`` with the guards of this module; ``source`` names the file in messages.

    Raises :class:`YAMLInputError` for the guards and ``yaml.YAMLError`` for malformed YAML.  A text
    parsed before in this process (the CLI reads the default schedule for its help texts, then
    loads it: 45 ms a parse) is not parsed again: a deep copy of the first result is returned.
    """
    import copy

    return copy.deepcopy(_parsed(text, source))


@functools.lru_cache(maxsize=16)
def _parsed(text: str, source: str):
    loader = StrictLoader(text)
    loader.source = source
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def check_int(value, where: str):
    """Raise :class:`InputError` for an integer of magnitude ``>= 2**63`` (from an expression or the command line)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= MAX_INT:
        digits = len(str(abs(value))) if value.bit_length() < 10_000 else int(value.bit_length() * 0.30103) + 1
        raise InputError(f"{where}: an integer of about {digits} digits; expected an integer of magnitude below 2**63")
    return value
