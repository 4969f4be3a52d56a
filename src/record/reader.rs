//! `trussclimb replay`: what a recording holds, read front to back so that a file cut at any
//! byte (a crash, a full disk) yields everything up to its last complete chunk.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use mcap::sans_io::linear_reader::{
    LinearReadEvent, LinearReader as SansIoReader, LinearReaderOptions,
};
use serde::Serialize;

use super::time::sim_time_s;
use super::writer::{END_META_NAME, STATUS_COMPLETE};
use super::{RecordError, topic};

/// The largest chunk or record read (1 GiB); the recorder's chunks hold one simulated second,
/// well under a megabyte.
const MAX_CHUNK_BYTES: usize = 1 << 30;

/// The largest decompressed size a chunk may claim per compressed byte, above
/// [`MIN_CHUNK_LIMIT`]. Messages of robotics data compress 3–30×; a claim far above that is a
/// corrupt header, and the reader would reserve and fill a buffer of the claimed size before
/// the chunk's CRC could refute it.
const MAX_COMPRESSION_RATIO: usize = 1000;
const MIN_CHUNK_LIMIT: usize = 1 << 20;

/// One topic of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicSummary {
    pub topic: String,
    /// Schema name, e.g. `foxglove.SceneUpdate`; empty for a schemaless channel.
    pub schema_name: String,
    /// Schema encoding, e.g. `protobuf` or `jsonschema`.
    pub schema_encoding: String,
    /// Message encoding, e.g. `protobuf` or `json`.
    pub message_encoding: String,
    pub message_count: u64,
    /// First and last log time, ns since the Unix epoch.
    pub first_log_time_ns: u64,
    pub last_log_time_ns: u64,
    /// The same as simulation time, seconds.
    pub first_time_s: f64,
    pub last_time_s: f64,
}

/// One attachment of a recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AttachmentSummary {
    pub name: String,
    pub media_type: String,
    pub size: usize,
}

/// What a recording holds (the output of `trussclimb replay`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplaySummary {
    pub path: PathBuf,
    /// The writer library from the MCAP header.
    pub library: String,
    pub profile: String,
    /// The file ends before its footer (cut or still being written): only the complete
    /// chunks before the cut are counted.
    pub truncated: bool,
    /// Why reading stopped before the end, if it did.
    pub stopped_by: Option<String>,
    /// The recorder finished it (`Recorder::finish`), rather than abandoning it.
    pub complete: bool,
    /// Complete chunks read.
    pub chunk_count: u64,
    pub message_count: u64,
    /// By topic name.
    pub topics: Vec<TopicSummary>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: Vec<AttachmentSummary>,
    /// The `verdict` of the last `/verdict` message, if any.
    pub verdict: Option<serde_json::Value>,
    /// Messages on `/contacts`.
    pub contact_count: u64,
}

/// One message of a recording, handed to [`read_recording`]'s callback in file order.
#[derive(Debug, Clone, Copy)]
pub struct RecordedMessage<'a> {
    pub topic: &'a str,
    /// Log time, ns since the Unix epoch ([`sim_time_s`] gives simulation time).
    pub log_time_ns: u64,
    /// The schema's name (e.g. `foxglove.FrameTransforms`); empty without a schema.
    pub schema_name: &'a str,
    /// The channel's message encoding (`protobuf`, `json`, `cdr`, …).
    pub message_encoding: &'a str,
    /// The message as recorded (protobuf, JSON or CDR, by topic).
    pub data: &'a [u8],
}

/// What a message callback returns: `Err` stops reading there, with the reason.
type OnMessage<'a> = dyn FnMut(RecordedMessage<'_>) -> Result<(), String> + 'a;

/// Accumulates records in file order.
#[derive(Default)]
struct Scan<'a> {
    on_message: Option<&'a mut OnMessage<'a>>,
    library: String,
    profile: String,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (String, u16, String)>,
    topics: BTreeMap<String, TopicSummary>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    attachments: Vec<AttachmentSummary>,
    verdict: Option<serde_json::Value>,
    chunks: u64,
    messages: u64,
    footer: bool,
}

impl Scan<'_> {
    /// Applies one record outside or inside a chunk.
    fn apply(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Header(h) => {
                self.library = h.library;
                self.profile = h.profile;
            }
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                self.channels
                    .insert(c.id, (c.topic, c.schema_id, c.message_encoding));
            }
            Record::Message { header, data } => {
                let (topic, schema_id, encoding) = self
                    .channels
                    .get(&header.channel_id)
                    .ok_or_else(|| format!("message on unknown channel {}", header.channel_id))?;
                let (schema_name, schema_encoding) =
                    self.schemas.get(schema_id).cloned().unwrap_or_default();
                if let Some(f) = self.on_message.as_mut() {
                    f(RecordedMessage {
                        topic,
                        log_time_ns: header.log_time,
                        schema_name: &schema_name,
                        message_encoding: encoding,
                        data: &data[..],
                    })?;
                }
                let t = header.log_time;
                let entry = self
                    .topics
                    .entry(topic.clone())
                    .or_insert_with(|| TopicSummary {
                        topic: topic.clone(),
                        schema_name,
                        schema_encoding,
                        message_encoding: encoding.clone(),
                        message_count: 0,
                        first_log_time_ns: t,
                        last_log_time_ns: t,
                        first_time_s: sim_time_s(t),
                        last_time_s: sim_time_s(t),
                    });
                entry.message_count += 1;
                entry.first_log_time_ns = entry.first_log_time_ns.min(t);
                entry.last_log_time_ns = entry.last_log_time_ns.max(t);
                entry.first_time_s = sim_time_s(entry.first_log_time_ns);
                entry.last_time_s = sim_time_s(entry.last_log_time_ns);
                if topic == topic::VERDICT && encoding == "json" {
                    let v: serde_json::Value = serde_json::from_slice(&data)
                        .map_err(|e| format!("{}: bad JSON: {e}", topic::VERDICT))?;
                    self.verdict = v.get("verdict").cloned();
                }
                self.messages += 1;
            }
            // Chunks are read whole by `records_of_chunk` in `replay_summary`.
            Record::Attachment { header, data, .. } => self.attachments.push(AttachmentSummary {
                name: header.name,
                media_type: header.media_type,
                size: data.len(),
            }),
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            Record::Footer(_) => self.footer = true,
            _ => {}
        }
        Ok(())
    }
}

/// Feeds `bytes` to an mcap reader with `options` and hands each record (opcode, body) to
/// `f`, stopping at the first error of either.
fn for_each_record(
    options: LinearReaderOptions,
    mut bytes: &[u8],
    mut f: impl FnMut(u8, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    let mut reader = SansIoReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| e.to_string())? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(bytes.len());
                reader.insert(n).copy_from_slice(&bytes[..n]);
                reader.notify_read(n);
                bytes = &bytes[n..];
            }
            LinearReadEvent::Record { data, opcode } => f(opcode, data)?,
        }
    }
    Ok(())
}

/// The records in one chunk record's `body`, checked whole before any is returned. mcap's
/// `ChunkReader` trusts the lengths inside a chunk (a corrupt one aborted the process on a
/// failed allocation) and checks no CRC, so the chunk is read here as a one-record stream
/// by mcap's own reader, with its CRC checked first and every length bounded (the
/// decompressed size by [`MAX_COMPRESSION_RATIO`] times the compressed one).
fn records_of_chunk(body: &[u8]) -> Result<Vec<Record<'static>>, String> {
    uncompressed_records_fit(body)?;
    let mut stream = Vec::with_capacity(9 + body.len());
    stream.push(op::CHUNK);
    stream.extend_from_slice(&(body.len() as u64).to_le_bytes());
    stream.extend_from_slice(body);
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(
            body.len()
                .saturating_mul(MAX_COMPRESSION_RATIO)
                .clamp(MIN_CHUNK_LIMIT, MAX_CHUNK_BYTES),
        );
    let mut out = Vec::new();
    for_each_record(options, &stream, |opcode, data| {
        let record = parse_record(opcode, data)?;
        out.push(record.into_owned());
        Ok(())
    })?;
    Ok(out)
}

/// mcap's `parse_record`, with the one layout it slices without checking checked first: an
/// attachment's body must hold its header, its data length and the 4-byte CRC after them.
fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    if opcode == op::ATTACHMENT && !attachment_fits(body) {
        return Err("an attachment record is shorter than its header and CRC".into());
    }
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// An attachment's body is log and create time (2 × u64), name and media type (each a u32
/// length and its bytes), the data's u64 length, the data and a u32 CRC.
fn attachment_fits(body: &[u8]) -> bool {
    let string_end = |at: usize| -> Option<usize> {
        let len = body.get(at..at + 4)?;
        let len = u32::from_le_bytes(len.try_into().ok()?) as usize;
        at.checked_add(4)?.checked_add(len)
    };
    let header_end = string_end(16).and_then(string_end);
    header_end.is_some_and(|end| end.saturating_add(8 + 4) <= body.len())
}

/// In a chunk stored without compression, every record (opcode, u64 length, body) ends
/// within the chunk. mcap's reader takes a record's length on trust there and subtracts it
/// from what the chunk has left, which overflows on a corrupt length.
fn uncompressed_records_fit(body: &[u8]) -> Result<(), String> {
    let Record::Chunk { header, data } = parse_record(op::CHUNK, body)? else {
        return Err("not a chunk".into());
    };
    if !header.compression.is_empty() {
        return Ok(());
    }
    let mut rest: &[u8] = &data;
    while !rest.is_empty() {
        let len = rest
            .get(1..9)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
        match len {
            Some(len) if len <= (rest.len() - 9) as u64 => rest = &rest[9 + len as usize..],
            _ => return Err("a record runs past the end of its uncompressed chunk".into()),
        }
    }
    Ok(())
}

/// Reads what `path` holds: topics with schema, encodings, counts and time range, metadata,
/// attachments, the verdict and the contact count. A file cut at any byte is read up to its
/// last complete chunk and marked `truncated`; a file that is not MCAP is an error.
pub fn replay_summary(path: &Path) -> Result<ReplaySummary, RecordError> {
    let data = std::fs::read(path).map_err(|error| RecordError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    replay_summary_of(&data, path)
}

/// [`replay_summary`] of a recording's bytes; `path` names it in errors.
pub fn replay_summary_of(data: &[u8], path: &Path) -> Result<ReplaySummary, RecordError> {
    scan(data, path, None)
}

/// Reads a recording's bytes like [`replay_summary_of`] and hands every message it holds to
/// `on_message`, in file order; an `Err` from it stops reading there (the summary is then
/// `truncated`, with the reason in `stopped_by`), as a corrupt chunk does.
pub fn read_recording(
    data: &[u8],
    path: &Path,
    mut on_message: impl FnMut(RecordedMessage<'_>) -> Result<(), String>,
) -> Result<ReplaySummary, RecordError> {
    scan(data, path, Some(&mut on_message))
}

fn scan<'a>(
    data: &[u8],
    path: &Path,
    on_message: Option<&'a mut OnMessage<'a>>,
) -> Result<ReplaySummary, RecordError> {
    let not_mcap = |reason: &str| RecordError::NotMcap {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    let magic = mcap::MAGIC;
    // A prefix of the magic is an empty, truncated recording; anything else there is not MCAP.
    if !data.starts_with(magic) && !magic.starts_with(data) {
        return Err(not_mcap("no MCAP magic at the start"));
    }
    let mut scan = Scan {
        on_message,
        ..Scan::default()
    };
    let mut stopped_by = None;
    if data.len() >= magic.len() {
        let options = LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(data.len());
        let result = for_each_record(options, data, |opcode, body| {
            if opcode != op::CHUNK {
                return scan.apply(parse_record(opcode, body)?);
            }
            // A chunk counts only if it decodes whole.
            let records =
                records_of_chunk(body).map_err(|e| format!("chunk {}: {e}", scan.chunks + 1))?;
            for r in records {
                scan.apply(r)?;
            }
            scan.chunks += 1;
            Ok(())
        });
        stopped_by = result.err();
    }
    let truncated = stopped_by.is_some() || !scan.footer || !data.ends_with(magic);
    let complete = scan
        .metadata
        .get(END_META_NAME)
        .and_then(|m| m.get("status"))
        .is_some_and(|s| s == STATUS_COMPLETE);
    let contact_count = scan
        .topics
        .get(topic::CONTACTS)
        .map_or(0, |t| t.message_count);
    Ok(ReplaySummary {
        path: path.to_path_buf(),
        library: scan.library,
        profile: scan.profile,
        truncated,
        stopped_by,
        complete,
        chunk_count: scan.chunks,
        message_count: scan.messages,
        topics: scan.topics.into_values().collect(),
        metadata: scan.metadata,
        attachments: scan.attachments,
        verdict: scan.verdict,
        contact_count,
    })
}
