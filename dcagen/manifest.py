"""``manifest.json`` of a generated package: the deployment and the verdicts, as data for
tools and executers (ASCII JSON, keys in a fixed order)."""

from __future__ import annotations

import json
from collections.abc import Sequence

from dcagen.geninfo import GENERATOR, Names, SpecInfo, Verdict
from dcagen.runtime import Deployment

__all__ = ["manifest"]


def manifest(deps: Sequence[Deployment], names: Names, spec: SpecInfo, verdicts: Sequence[Verdict]) -> str:
    """The text of ``manifest.json``."""
    roots = []
    for d in deps:
        host = {i.path: i.host for i in d.instances}
        roots.append(
            {
                "root": d.root,
                "supervisors": [
                    {
                        "path": i.path,
                        "type": i.type_name,
                        "host": i.host,
                        "parent": i.parent,
                        "module": f"supervisors.{names.modules[i.type_name]}",
                    }
                    for i in d.instances
                    if i.kind == "group"
                ],
                "controllers": [
                    {
                        "path": i.path,
                        "type": i.type_name,
                        "host": i.host,
                        "args": list(i.args),
                        "parent": i.parent,
                    }
                    for i in d.instances
                    if i.kind == "controller"
                ],
                "connection_sets": [
                    {
                        "id": cs.set_id,
                        "group": cs.group,
                        "owner": cs.owner,
                        "label": cs.label,
                        "connections": [
                            {
                                "src": src,
                                "src_host": host.get(src.rsplit(".", 1)[0], ""),
                                "dst": dst,
                                "dst_host": host.get(dst.rsplit(".", 1)[0], ""),
                            }
                            for src, dst in cs.routes
                        ],
                    }
                    for cs in d.connection_sets
                ],
            }
        )
    doc = {
        "generator": GENERATOR,
        "spec": spec.name,
        "spec_sha256": spec.sha256,
        "sources_sha256": spec.sources_sha256,
        "roots": roots,
        "verdicts": [
            {
                "root": v.root,
                "check": v.check,
                "status": v.status,
                "subject": v.subject,
                "accepted": v.accepted,
            }
            for v in verdicts
        ],
    }
    return json.dumps(doc, indent=2, ensure_ascii=True) + "\n"
