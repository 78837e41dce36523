"""``bag reindex``: make a bag whose recorder did not close it whole again.

A recorder that was killed leaves its .mcap without the summary section and
the bag without metadata.yaml (both are written at close), so neither
``bag info`` nor rosbags' AnyReader opens it. The recorder puts its chunks on
disk at least every ``recorder.flush_period`` and its custom data in
``sanm_custom_data.yaml`` from the start; this reads every complete record of
the .mcap with the ``mcap`` library's stream reader (a truncated last record
ends the scan), and writes them again as a complete bag with rosbags' writer
(:class:`sanm_bringup.fast_bag.BagWriter`) in place: a new .mcap and
metadata.yaml; the original file is kept beside it as ``<name>.mcap.unindexed``.
As ``ros2 bag reindex`` does for rosbag2, it leaves the messages as recorded.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import yaml

from .bagio import BagError

CUSTOM_DATA_SIDECAR = "sanm_custom_data.yaml"


def read_records(mcap_file: Path) -> tuple[dict, dict, list, bool]:
    """(schemas by id, channels by id, [(channel id, log time, data)], truncated)."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, msgs, truncated = {}, {}, [], False
    with open(mcap_file, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    msgs.append((rec.channel_id, rec.log_time, bytes(rec.data)))
        except Exception:       # a truncated or damaged tail (mcap, struct or EOF errors) ends the scan
            truncated = True
    return schemas, channels, msgs, truncated


def reindex(bag: str | Path) -> dict:
    """Rebuild ``bag`` (a directory with one .mcap) in place; returns a summary dict."""
    from sanm_common.typestore import typestore

    from .fast_bag import BagWriter
    from .recording import offered_qos

    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"{bag}: no such bag directory")
    mcaps = sorted(p for p in bag.glob("*.mcap"))
    if len(mcaps) != 1:
        raise BagError(f"{bag}: expected one .mcap file, found {len(mcaps)}")
    src = mcaps[0]
    schemas, channels, msgs, truncated = read_records(src)
    if not channels:
        raise BagError(f"{src}: no channel record could be read (nothing to rebuild)")
    ts = typestore()
    sidecar = bag / CUSTOM_DATA_SIDECAR
    custom = yaml.safe_load(sidecar.read_text()) if sidecar.is_file() else {}
    tmp_parent = bag.parent / f".{bag.name}.reindex"
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp_parent.mkdir()
    out = tmp_parent / bag.name                 # the .mcap is named after its directory
    w = BagWriter(out)
    for k, v in sorted((custom or {}).items()):
        w.set_custom_data(str(k), str(v))
    w.set_custom_data("sanm.reindexed", "true (the recorder did not close this bag; bag reindex rebuilt it)")
    w.open()
    conns = {}
    unknown = set()
    for cid, ch in sorted(channels.items()):
        name = schemas[ch.schema_id].name if ch.schema_id in schemas else None
        if name is None or name not in ts.types:
            unknown.add(ch.topic)
            continue
        conns[cid] = w.add_connection(ch.topic, name, typestore=ts, serialization_format=ch.message_encoding,
                                      offered_qos_profiles=offered_qos())
    kept = 0
    for cid, t, data in msgs:
        if cid in conns:
            w.write(conns[cid], t, data)
            kept += 1
    w.close()
    src.rename(src.with_name(src.name + ".unindexed"))
    for f in out.iterdir():
        f.rename(bag / f.name)
    shutil.rmtree(tmp_parent)
    sidecar.unlink(missing_ok=True)           # now in metadata.yaml
    return {"messages": kept, "topics": len(conns), "truncated": truncated, "skipped_topics": sorted(unknown)}
