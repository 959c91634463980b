//! `trajectories.mcap`: the recorded trials, one topic per (point, trial, controller) and one
//! message per step, JSON-encoded with a JSON Schema so that Foxglove's Plot and Raw Message
//! panels read it; the config and `summary.json` as attachments; the campaign's identity as a
//! metadata record.

use super::data::{Recording, topic};
use super::foxglove::{self, CameraInfo};
use super::step::{StepMessage, schema};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub const FILE: &str = "trajectories.mcap";
/// The metadata record that holds the campaign's identity.
pub const METADATA: &str = "laservs";
const SCHEMA_NAME: &str = "laservs.Step";

/// Why `trajectories.mcap` could not be written or read. Each message starts with the file's
/// path, or the channel's topic. The underlying error is quoted in the message, so it is a
/// field and not a `#[source]`: a report that walks the chain would repeat it.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// Creating, syncing, renaming or reading the file.
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// The MCAP library refused a record, or could not parse the file.
    #[error("{path}: {cause}")]
    Mcap {
        path: PathBuf,
        cause: mcap::McapError,
    },
    /// A trial's channel lacks one of its metadata keys.
    #[error("channel {topic} has no `{key}` metadata")]
    MissingMetadata { topic: String, key: String },
    /// A trial's channel has a metadata value that is not a number.
    #[error("channel {topic}: `{key}`: {cause}")]
    BadMetadata {
        topic: String,
        key: String,
        cause: std::num::ParseIntError,
    },
    /// A channel's topic is not the one its metadata name (`expected`).
    #[error("{path}: channel {topic} has the metadata of {expected}")]
    TopicMismatch {
        path: PathBuf,
        topic: String,
        expected: String,
    },
    /// A message that does not decode as a step.
    #[error("{path}: {topic}: {cause}")]
    BadStep {
        path: PathBuf,
        topic: String,
        cause: serde_json::Error,
    },
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RecordingError + '_ {
    move |cause| RecordingError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

fn mcap_error(path: &Path) -> impl FnOnce(mcap::McapError) -> RecordingError + '_ {
    move |cause| RecordingError::Mcap {
        path: path.to_path_buf(),
        cause,
    }
}

/// Writes the recordings one by one to a temporary file that becomes `path` on `finish`; a
/// writer dropped before that leaves no file behind.
pub struct McapWriter {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    schema_id: u16,
    /// The Foxglove schemas' ids, in `foxglove::SCHEMAS` order.
    foxglove_ids: [u16; 3],
    cameras: Vec<CameraInfo>,
    tmp: PathBuf,
    path: PathBuf,
}

impl McapWriter {
    /// `identity` becomes the `laservs` metadata record; `cameras` (the rig's, in order) give
    /// the Foxglove topics their calibration and image size.
    pub fn create(
        path: &Path,
        identity: &BTreeMap<String, String>,
        cameras: &[CameraInfo],
    ) -> Result<Self, RecordingError> {
        let tmp = crate::output::temp_path(path, "tmp").map_err(io_error(path))?;
        let file = File::create(&tmp).map_err(io_error(&tmp))?;
        let mut this = Self {
            writer: None,
            schema_id: 0,
            foxglove_ids: [0; 3],
            cameras: cameras.to_vec(),
            tmp,
            path: path.to_path_buf(),
        };
        // Level 9 and 4 MiB chunks: a third smaller than the defaults on trajectories (whose
        // steps repeat each other), still tens of MB/s.
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(9)
            .chunk_size(Some(4 << 20))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(mcap_error(path))?;
        this.schema_id = writer
            .add_schema(
                SCHEMA_NAME,
                "jsonschema",
                serde_json::to_string(&schema())
                    .expect("the schema serialises")
                    .as_bytes(),
            )
            .map_err(mcap_error(path))?;
        for (id, (name, _, text)) in this.foxglove_ids.iter_mut().zip(foxglove::SCHEMAS) {
            // Byte for byte the vendored file.
            *id = writer
                .add_schema(name, "jsonschema", text.as_bytes())
                .map_err(mcap_error(path))?;
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA.into(),
                metadata: identity.clone(),
            })
            .map_err(mcap_error(path))?;
        this.writer = Some(writer);
        Ok(this)
    }

    fn writer(&mut self) -> &mut mcap::Writer<BufWriter<File>> {
        self.writer.as_mut().expect("present until finish")
    }

    /// One topic with one message per step; `log_time` is the simulated time in ns.
    pub fn write(&mut self, rec: &Recording) -> Result<(), RecordingError> {
        let metadata = BTreeMap::from([
            ("point".to_string(), rec.point.to_string()),
            ("trial".to_string(), rec.trial.to_string()),
            ("controller".to_string(), rec.controller.clone()),
            ("reasons".to_string(), rec.reasons.join(",")),
        ]);
        let schema_id = self.schema_id;
        let path = self.path.clone();
        let writer = self.writer();
        let channel = writer
            .add_channel(schema_id, &rec.topic(), "json", &metadata)
            .map_err(mcap_error(&path))?;
        for step in &rec.steps {
            let time = (step.t * 1e9).round() as u64;
            let data = serde_json::to_vec(step).expect("a step serialises");
            writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: channel,
                        sequence: step.k,
                        log_time: time,
                        publish_time: time,
                    },
                    &data,
                )
                .map_err(mcap_error(&path))?;
        }
        let ids = self.foxglove_ids;
        let messages = foxglove::messages(&rec.steps, &self.cameras);
        let writer = self.writer();
        let mut channels = BTreeMap::new();
        for m in messages {
            let key = (m.camera, m.topic as u8);
            let (channel, sequence) = match channels.get_mut(&key) {
                Some((c, n)) => {
                    *n += 1;
                    (*c, *n)
                }
                None => {
                    let schema = m.topic.schema();
                    let mut meta = metadata.clone();
                    meta.insert("camera".into(), m.camera.to_string());
                    let c = writer
                        .add_channel(
                            ids[schema],
                            &m.topic.of(&rec.topic(), m.camera),
                            "json",
                            &meta,
                        )
                        .map_err(mcap_error(&path))?;
                    channels.insert(key, (c, 0u32));
                    (c, 0)
                }
            };
            writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: channel,
                        sequence,
                        log_time: m.log_time,
                        publish_time: m.log_time,
                    },
                    &m.data,
                )
                .map_err(mcap_error(&path))?;
        }
        Ok(())
    }

    /// Adds the attachments (name, media type, bytes), writes the summary section and renames
    /// the file into place.
    pub fn finish(mut self, attachments: &[(&str, &str, &[u8])]) -> Result<(), RecordingError> {
        let path = self.path.clone();
        let mut writer = self.writer.take().expect("present until finish");
        let result = (|| -> Result<(), RecordingError> {
            for (name, media_type, data) in attachments {
                writer
                    .attach(&mcap::Attachment {
                        log_time: 0,
                        create_time: 0,
                        name: (*name).into(),
                        media_type: (*media_type).into(),
                        data: std::borrow::Cow::Borrowed(data),
                    })
                    .map_err(mcap_error(&path))?;
            }
            writer.finish().map_err(mcap_error(&path))?;
            let file = writer
                .into_inner()
                .into_inner()
                .map_err(|e| io_error(&path)(e.into_error()))?;
            file.sync_all().map_err(io_error(&path))?;
            std::fs::rename(&self.tmp, &path).map_err(io_error(&path))
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Drop for McapWriter {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            drop(writer);
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Everything `trajectories.mcap` holds, read back.
#[derive(Clone, Debug, Default)]
pub struct Recorded {
    pub recordings: Vec<Recording>,
    pub identity: BTreeMap<String, String>,
    /// Name and bytes of each attachment, in file order.
    pub attachments: Vec<(String, Vec<u8>)>,
}

fn channel_key<'a>(channel: &'a mcap::Channel, key: &str) -> Result<&'a str, RecordingError> {
    channel
        .metadata
        .get(key)
        .map(String::as_str)
        .ok_or_else(|| RecordingError::MissingMetadata {
            topic: channel.topic.clone(),
            key: key.to_string(),
        })
}

/// Reads every recording, the identity and the attachments. Each message must decode as a
/// [`StepMessage`] and each channel's topic must match its metadata.
pub fn read(path: &Path) -> Result<Recorded, RecordingError> {
    let bytes = std::fs::read(path).map_err(io_error(path))?;
    let err = |e| mcap_error(path)(e);
    let mut out = Recorded::default();
    let mut index: BTreeMap<u16, usize> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).map_err(err)? {
        let message = message.map_err(err)?;
        let channel = &message.channel;
        // The Foxglove topics beside each trial are for viewers; the report reads the steps.
        if channel
            .schema
            .as_ref()
            .is_none_or(|s| s.name != SCHEMA_NAME)
        {
            continue;
        }
        let slot = match index.get(&channel.id) {
            Some(&i) => i,
            None => {
                let parse = |key: &str| -> Result<u64, RecordingError> {
                    channel_key(channel, key)?.parse().map_err(|cause| {
                        RecordingError::BadMetadata {
                            topic: channel.topic.clone(),
                            key: key.to_string(),
                            cause,
                        }
                    })
                };
                let rec = Recording {
                    point: parse("point")? as usize,
                    trial: parse("trial")? as u32,
                    controller: channel_key(channel, "controller")?.to_string(),
                    reasons: channel_key(channel, "reasons")?
                        .split(',')
                        .map(str::to_string)
                        .collect(),
                    steps: Vec::new(),
                };
                if rec.topic() != channel.topic {
                    return Err(RecordingError::TopicMismatch {
                        path: path.to_path_buf(),
                        topic: channel.topic.clone(),
                        expected: topic(rec.point, rec.trial, &rec.controller),
                    });
                }
                out.recordings.push(rec);
                index.insert(channel.id, out.recordings.len() - 1);
                out.recordings.len() - 1
            }
        };
        let step: StepMessage =
            serde_json::from_slice(&message.data).map_err(|cause| RecordingError::BadStep {
                path: path.to_path_buf(),
                topic: channel.topic.clone(),
                cause,
            })?;
        out.recordings[slot].steps.push(step);
    }
    if let Some(summary) = mcap::Summary::read(&bytes).map_err(err)? {
        for i in &summary.metadata_indexes {
            let m = mcap::read::metadata(&bytes, i).map_err(err)?;
            if m.name == METADATA {
                out.identity = m.metadata;
            }
        }
        for i in &summary.attachment_indexes {
            let a = mcap::read::attachment(&bytes, i).map_err(err)?;
            out.attachments.push((a.name, a.data.into_owned()));
        }
    }
    Ok(out)
}
