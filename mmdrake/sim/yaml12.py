"""Reading a scenario's YAML safely, as YAML 1.2, into plain data.

PyYAML reads YAML 1.1, where `1e9` is a string and `yes` a boolean; here the
core schema of YAML 1.2 resolves plain scalars (`1e9` and `3e0` are numbers, only
`true`/`false` are booleans, `0755` is decimal). The document is composed into
nodes first and measured (`limits.MAX_NODES` with aliases expanded, `MAX_DEPTH`,
`MAX_STRING`) before any value is built from it, so an alias bomb fails fast in
little memory. A duplicate key is an error naming it and its line; a local tag
(`!Box`) is kept on a mapping as {"__tag__": "Box", ...} and marked on a scalar or
a list (`BadTag`), for the schema check to report against its field.
"""

import re

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

from mmdrake.sim import limits
from mmdrake.sim.config import ScenarioError


class BadTag:
    """A local tag on a scalar or a list: an error wherever it stands."""

    def __init__(self, tag: str, kind: str):
        self.tag, self.kind = tag, kind

    def __repr__(self):
        return f"!{self.tag} on a {self.kind}"


class _Resolver(BaseResolver):
    """The YAML 1.2 core schema's plain scalars."""


for _tag, _pattern, _first in (
        ("bool", r"true|True|TRUE|false|False|FALSE", "tTfF"),
        ("int", r"[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+", "-+0123456789"),
        ("float", r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?"
                  r"|[-+]?\.(inf|Inf|INF)|\.(nan|NaN|NAN)", "-+0123456789."),
        ("null", r"~|null|Null|NULL|", ["~", "n", "N", ""])):
    _Resolver.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}",
                                    re.compile(f"^(?:{_pattern})$"), list(_first))


class _DuplicateKey(Exception):
    def __init__(self, key, line: int, first: int):
        self.key, self.line, self.first = key, line, first


class _Constructor(SafeConstructor):
    """Safe construction: duplicate keys refused, 1.2 integers, local tags kept."""

    def construct_yaml_int(self, node):
        text = self.construct_scalar(node)
        if text.startswith(("0o", "0x")):
            return int(text[2:], 8 if text[1] == "o" else 16)
        return int(text)

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except (yaml.YAMLError, _DuplicateKey):
            raise
        except Exception as e:  # a hostile `!!float x`, `!!timestamp x`, 5000 digits
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            raise yaml.constructor.ConstructorError(
                None, None, f"cannot read {tag} {limits.clip(repr(node.value), 40)}: "
                f"{limits.clip(e, 60)}", node.start_mark) from None

    def construct_mapping(self, node, deep=False):
        if not isinstance(node, MappingNode):  # `!!set [1]`, `!!omap 3`
            raise yaml.constructor.ConstructorError(
                None, None, f"expected a mapping for "
                f"{node.tag.replace('tag:yaml.org,2002:', '!!')}", node.start_mark)
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    raise _DuplicateKey(key, line, seen[key])
                seen[key] = line
            except TypeError:
                pass  # unhashable: the base class reports it
        return super().construct_mapping(node, deep=deep)


def _local_tag(loader, suffix, node):
    if isinstance(node, MappingNode):
        return {"__tag__": suffix, **loader.construct_mapping(node, deep=True)}
    return BadTag(suffix, "list" if isinstance(node, SequenceNode) else "value")


_Constructor.add_constructor("tag:yaml.org,2002:int", _Constructor.construct_yaml_int)
_Constructor.add_multi_constructor("!", _local_tag)


class _TooMany(Exception):
    pass


try:
    from yaml.cyaml import CParser
except ImportError:  # PyYAML built without libyaml
    CParser = None
else:
    class _CLoader(CParser, _Constructor, _Resolver):
        """The same with libyaml's parser and composer (fast; no count as it
        composes)."""

        def __init__(self, stream):
            CParser.__init__(self, stream)
            _Constructor.__init__(self)
            _Resolver.__init__(self)


def _node_bound(text: str) -> int:
    """An upper bound on the nodes of a document. Past the root, every node is
    brought in by one of these characters: a key and its value by `:` or `?`, an
    item by `-` or `,` (a key and its empty value in a flow mapping), a flow
    collection and its first entry by `[` or `{`."""
    return 1 + 2 * sum(text.count(c) for c in ",:-?[") + 3 * text.count("{")


def _loader(text: str):
    """libyaml's composer when the document cannot hold more than 3 x MAX_NODES
    nodes (about 300 bytes each), else PyYAML's, which stops at MAX_NODES as it
    composes (slower, and as bounded in memory)."""
    if CParser is not None and _node_bound(text) <= 3 * limits.MAX_NODES:
        try:
            return _CLoader(text)
        except UnicodeEncodeError:  # a lone surrogate: PyYAML's reader names it
            pass
    return Loader(text)


class Loader(Reader, Scanner, Parser, Composer, _Constructor, _Resolver):
    """PyYAML's safe loader with the 1.2 resolver, the checks above, and a count of
    the nodes composed (the memory a document takes before it is measured)."""

    def __init__(self, stream):
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        Composer.__init__(self)
        _Constructor.__init__(self)
        _Resolver.__init__(self)
        self._composed = 0

    def compose_node(self, parent, index):
        self._composed += 1
        if self._composed > limits.MAX_NODES:
            raise _TooMany
        return super().compose_node(parent, index)


def _measure(root, source: str):
    """Raises ScenarioError when the node graph, aliases expanded, passes a limit.

    Stops counting at the limit, so a recursive or exponential alias graph costs
    no more than a document at the limit."""
    count = 0
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        line = f"line {node.start_mark.line + 1}"
        if count > limits.MAX_NODES:
            raise ScenarioError(source, "", f"more than {limits.MAX_NODES} values with "
                                "aliases expanded (limits.MAX_NODES)")
        if depth > limits.MAX_DEPTH:
            raise ScenarioError(source, line, f"nested more than {limits.MAX_DEPTH} "
                                "levels deep (limits.MAX_DEPTH)")
        if isinstance(node, ScalarNode):
            if len(node.value) > limits.MAX_STRING:
                raise ScenarioError(source, line, f"a value of {len(node.value)} "
                                    f"characters; at most {limits.MAX_STRING} "
                                    "(limits.MAX_STRING)")
        elif isinstance(node, SequenceNode):
            stack.extend((n, depth + 1) for n in node.value)
        else:
            stack.extend((n, depth + 1) for pair in node.value for n in pair)


def _yaml_problem(e: yaml.YAMLError, text: str) -> tuple[str, str]:
    """(where, problem) of a YAML error, on one line."""
    if isinstance(e, yaml.reader.ReaderError):
        line = text.count("\n", 0, e.position) + 1
        char = e.character
        code = ord(char) if isinstance(char, str) else char
        return f"line {line}", f"character #x{code:04x} is not allowed in YAML"
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    where = f"line {mark.line + 1}" if mark else "(syntax)"
    return where, f"not valid YAML: {getattr(e, 'problem', None) or e}"


def parse(text: str, source: str):
    """The data of one YAML document (None when empty); ScenarioError on any problem."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > limits.MAX_FILE_BYTES:
        raise ScenarioError(source, "", f"{size} bytes; at most {limits.MAX_FILE_BYTES}"
                            " (limits.MAX_FILE_BYTES)")
    loader = None
    try:
        loader = _loader(text)
        try:
            node = loader.get_single_node()
        except _TooMany:
            raise ScenarioError(source, "", f"more than {limits.MAX_NODES} values "
                                "(limits.MAX_NODES)") from None
        except RecursionError:
            raise ScenarioError(source, "", f"nested more than {limits.MAX_DEPTH} "
                                "levels deep (limits.MAX_DEPTH)") from None
        if node is None:
            return None
        _measure(node, source)
        try:
            return loader.construct_document(node)
        except _DuplicateKey as e:
            raise ScenarioError(source, f"line {e.line}", f"duplicate key "
                                f"{limits.shorten(e.key)} (first at line {e.first})"
                                ) from None
        except yaml.YAMLError:
            raise
        except Exception as e:  # PyYAML's own constructors on hostile input
            raise ScenarioError(source, "", f"cannot read a value: "
                                f"{limits.clip(e)}") from None
    except yaml.YAMLError as e:
        where, problem = _yaml_problem(e, text)
        raise ScenarioError(source, where, problem) from None
    finally:
        if loader is not None:
            loader.dispose()
