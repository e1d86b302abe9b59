"""Safe XML parsing for DAVE-ML files, with :mod:`xml.parsers.expat` directly.

Any entity declaration (internal, external or unparsed), any reference to an undeclared entity
and any external DTD loading is refused before an element is built, so neither an
entity-expansion bomb nor an external-entity read can happen. A ``<!DOCTYPE>`` naming the public
DAVE-ML DTD, as every NESC file does, is accepted (the DTD is never fetched).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.parsers import expat

from flightsim.daveml.elements import DaveMLError
from flightsim.validation import MAX_XML_DEPTH


def _local(name: str) -> str:
    return name.rsplit(" ", 1)[-1]


def parse_xml_safely(
    data: bytes | str, source: str = "<DAVE-ML>"
) -> tuple[ET.Element, dict[ET.Element, int]]:
    """Parse XML with entity declarations, entity references and external DTDs refused.

    Parameters
    ----------
    data
        The document.
    source
        Name used in error messages (the file path).

    Returns
    -------
    root : xml.etree.ElementTree.Element
        The document element; tags and attribute names are local names (namespaces stripped,
        DAVE-ML and MathML names do not collide).
    lines : dict
        Line number of every element.

    Raises
    ------
    DaveMLError
        If the document declares an entity (the "billion laughs" bomb and XXE both need one),
        references an undeclared entity, or is not well-formed.
    """
    parser = expat.ParserCreate(namespace_separator=" ")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    builder = ET.TreeBuilder()
    lines: dict[ET.Element, int] = {}

    def refuse(message: str) -> None:
        raise DaveMLError(message, file=source, line=parser.CurrentLineNumber)

    def entity_decl(name, is_param, value, base, system_id, public_id, notation):  # noqa: ANN001
        kind = "parameter entity" if is_param else "entity"
        if system_id is not None or public_id is not None:
            refuse(
                f"external {kind} {name!r} (SYSTEM {system_id!r}) declared; external entities "
                "are refused for safety (a DAVE-ML file needs none)"
            )
        refuse(
            f"internal {kind} {name!r} declared; entity declarations are refused for safety "
            "(entity expansion can exhaust memory, and a DAVE-ML file needs none)"
        )

    def unparsed_decl(name, base, system_id, public_id, notation):  # noqa: ANN001
        refuse(f"unparsed external entity {name!r} (SYSTEM {system_id!r}) refused for safety")

    def skipped(name: str, is_param: bool) -> None:
        refuse(f"reference to undeclared entity {name!r}; entities are refused for safety")

    def external_ref(context, base, system_id, public_id):  # noqa: ANN001
        refuse(f"external entity or DTD {system_id!r} would be loaded; refused for safety")

    depth = [0]

    def start(tag: str, attrs: dict[str, str]) -> None:
        depth[0] += 1
        if depth[0] > MAX_XML_DEPTH:  # before the tree is built: deep MathML cannot recurse
            refuse(f"elements nested deeper than {MAX_XML_DEPTH}; expected at most "
                   f"{MAX_XML_DEPTH} levels (a DAVE-ML file needs about 12)")
        el = builder.start(_local(tag), {_local(k): v for k, v in attrs.items()})
        lines[el] = parser.CurrentLineNumber

    def end(tag: str) -> None:
        depth[0] -= 1
        builder.end(_local(tag))

    parser.buffer_text = True
    parser.EntityDeclHandler = entity_decl
    parser.UnparsedEntityDeclHandler = unparsed_decl
    parser.SkippedEntityHandler = skipped
    parser.ExternalEntityRefHandler = external_ref
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = builder.data
    try:
        if isinstance(data, str):
            parser.Parse(data.encode("utf-8"), True)
        else:
            parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise DaveMLError(f"not well-formed XML: {exc}", file=source) from None
    except (LookupError, UnicodeError, ValueError) as exc:  # an unknown or lying encoding
        if isinstance(exc, DaveMLError):
            raise
        raise DaveMLError(f"not a readable XML file: {type(exc).__name__}: {exc}; expected UTF-8 "
                          "(or another encoding Python knows)", file=source) from None
    try:
        return builder.close(), lines
    except (AssertionError, SyntaxError) as exc:  # expat stopped before the end
        raise DaveMLError(f"not well-formed XML: {exc}", file=source) from None
