"""``bag reindex``: make a bag whole again from its .mcap.

A recorder that was killed leaves its .mcap without the summary section and
the bag without metadata.yaml (both are written at close), so neither
``bag info`` nor rosbags' AnyReader opens it. The recorder puts its chunks on
disk at least every ``recorder.flush_period``, and its custom data into the
.mcap from the start (an MCAP Metadata record,
:data:`sanm_bringup.bags.bag_session.CUSTOM_DATA_RECORD`); this reads every complete
record of the .mcap with the ``mcap`` library's stream reader (a truncated last
record ends the scan), and writes them again as a complete bag with rosbags'
writer (:class:`sanm_bringup.bags.fast_bag.BagWriter`) in place: a new .mcap and
metadata.yaml; the original file is kept beside it as ``<name>.mcap.unindexed``.
As ``ros2 bag reindex`` does for rosbag2, it leaves the messages as recorded.

No custom data entry it can read is lost: those of the old metadata.yaml (a bag
that was closed), of rosbags' own Metadata record in the .mcap (written at the
close), of the recorder's record from the start, and of the sidecar file of
bags of earlier revisions, the later source winning where two have a key.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import yaml

from .bagio import BagError

#: bags of earlier revisions kept their custom data in this file until the close
CUSTOM_DATA_SIDECAR = "sanm_custom_data.yaml"


def read_records(mcap_file: Path) -> tuple[dict, dict, list, bool, dict]:
    """(schemas by id, channels by id, [(channel id, log time, data)], truncated,
    Metadata records by name: {name: {key: value}})."""
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, msgs, truncated, metadata = {}, {}, [], False, {}
    with open(mcap_file, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    msgs.append((rec.channel_id, rec.log_time, bytes(rec.data)))
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
        except Exception:       # a truncated or damaged tail (mcap, struct or EOF errors) ends the scan
            truncated = True
    return schemas, channels, msgs, truncated, metadata


def _custom_of_metadata_yaml(text: str) -> dict:
    """metadata.yaml's custom_data (rosbag2 format), {} when there is none to read."""
    try:
        doc = yaml.safe_load(text)
        info = doc.get("rosbag2_bagfile_information", {}) if isinstance(doc, dict) else {}
        custom = info.get("custom_data") or {}
        return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}
    except (yaml.YAMLError, AttributeError):
        return {}


def custom_data_of(bag: Path, metadata: dict) -> dict:
    """Every custom data entry readable for ``bag`` (module docstring), from the oldest
    source to the newest: the sidecar, the recorder's record, rosbags' record, metadata.yaml."""
    from .bag_session import CUSTOM_DATA_RECORD
    out: dict = {}
    sidecar = bag / CUSTOM_DATA_SIDECAR
    if sidecar.is_file():
        try:
            side = yaml.safe_load(sidecar.read_text()) or {}
            out.update({str(k): str(v) for k, v in side.items()} if isinstance(side, dict) else {})
        except yaml.YAMLError:
            pass
    out.update(metadata.get(CUSTOM_DATA_RECORD, {}))
    if "serialized_metadata" in metadata.get("rosbag2", {}):
        out.update(_custom_of_metadata_yaml(metadata["rosbag2"]["serialized_metadata"]))
    meta = bag / "metadata.yaml"
    if meta.is_file():
        out.update(_custom_of_metadata_yaml(meta.read_text(errors="replace")))
    return out


def reindex(bag: str | Path, compress: bool = True) -> dict:
    """Rebuild ``bag`` (a directory with one .mcap) in place; returns a summary dict.
    ``compress``: zstd chunks, as the recorder writes them (the scan reads either kind)."""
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
    schemas, channels, msgs, truncated, metadata = read_records(src)
    if not channels:
        raise BagError(f"{src}: no channel record could be read (nothing to rebuild)")
    ts = typestore()
    closed = (bag / "metadata.yaml").is_file()
    custom = custom_data_of(bag, metadata)
    custom.pop("sanm.reindexed", None)
    tmp_parent = bag.parent / f".{bag.name}.reindex"
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp_parent.mkdir()
    out = tmp_parent / bag.name                 # the .mcap is named after its directory
    w = BagWriter(out, compress=compress)
    for k, v in sorted(custom.items()):
        w.set_custom_data(str(k), str(v))
    w.set_custom_data("sanm.reindexed", "true (bag reindex rebuilt it from its .mcap"
                      + ("" if closed else "; its recorder had not closed it") + ")")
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
    (bag / CUSTOM_DATA_SIDECAR).unlink(missing_ok=True)      # now in metadata.yaml
    return {"messages": kept, "topics": len(conns), "truncated": truncated, "skipped_topics": sorted(unknown),
            "custom_data": len(custom)}
