"""Encodes and decodes the Rust test's messages with rosbags, an independent CDR implementation.

argv: cases.json (type, JSON value, our CDR hex), our msg/ directory, our idl/ directory of standard types.
Prints JSON: per case rosbags' bytes and whether it round-trips ours; and whether our standard .msg
definitions declare the same fields as rosbags' built-in ROS 2 Jazzy definitions.
"""
import json
import sys
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

NUMPY = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}


def msg_types(directory, package):
    out = {}
    for path in sorted(Path(directory).glob("*.msg")):
        out.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
    return out


def convert(store, node, value):
    nodetype, detail = node
    if nodetype == Nodetype.BASE:
        return value
    if nodetype == Nodetype.NAME:
        return build(store, detail, value)
    (sub, _size) = detail
    if sub[0] == Nodetype.BASE and sub[1][0] not in ("string", "wstring"):
        return np.array(value, dtype=NUMPY[sub[1][0]])
    return [convert(store, sub, v) for v in value]


def build(store, typename, value):
    _consts, fields = store.fielddefs[typename]
    return store.types[typename](**{name: convert(store, node, value[name]) for name, node in fields})


def field_signature(store, typename):
    def node_sig(node):
        nodetype, detail = node
        if nodetype == Nodetype.BASE:
            return detail[0]
        if nodetype == Nodetype.NAME:
            return detail
        return (int(nodetype), node_sig(detail[0]), detail[1])
    return [(name, node_sig(node)) for name, node in store.fielddefs[typename][1]]


def main():
    cases = json.loads(Path(sys.argv[1]).read_text())
    ours_dir, idl_dir = Path(sys.argv[2]), Path(sys.argv[3])
    jazzy = get_typestore(Stores.ROS2_JAZZY)

    # Our standard definitions, parsed by rosbags, must equal rosbags' own Jazzy ones.
    mismatches, compared = [], 0
    for package_dir in sorted(idl_dir.iterdir()):
        for typename, (consts, fields) in msg_types(package_dir / "msg", package_dir.name).items():
            if typename not in jazzy.fielddefs:
                continue  # grid_map_msgs and Autoware's are not part of rosbags' store
            probe = get_typestore(Stores.EMPTY)
            probe.register({typename: (consts, fields)})
            compared += 1
            if field_signature(probe, typename) != field_signature(jazzy, typename):
                mismatches.append(typename)

    # Packages rosbags does not ship (grid_map_msgs, Autoware's, possibly unique_identifier_msgs)
    # are registered from our .msg texts, dependencies first: register() resolves them at once.
    store = get_typestore(Stores.ROS2_JAZZY)
    for package in ("unique_identifier_msgs", "grid_map_msgs", "autoware_perception_msgs"):
        missing = {name: definition
                   for name, definition in msg_types(idl_dir / package / "msg", package).items()
                   if name not in store.fielddefs}
        store.register(missing)
    store.register(msg_types(ours_dir, "interaction_transformer_msgs"))
    results = []
    for case in cases:
        typename = case["type"]
        message = build(store, typename, case["value"])
        python_bytes = bytes(store.serialize_cdr(message, typename))
        rust_bytes = bytes.fromhex(case["cdr_hex"])
        decoded = store.deserialize_cdr(rust_bytes, typename)
        round_trip = bytes(store.serialize_cdr(decoded, typename)) == rust_bytes
        results.append({"type": typename, "python_hex": python_bytes.hex(), "python_decodes_rust": round_trip})
    print(json.dumps({"results": results, "definition_mismatches": mismatches, "definitions_compared": compared}))


if __name__ == "__main__":
    main()
