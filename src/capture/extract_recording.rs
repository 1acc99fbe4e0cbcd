//! `capture extract` over an MCAP file or a ROS 1 bag: the topics' roles and types checked,
//! pass 1 over header stamps, the plan, pass 2 decoding the planned images and clouds.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::capture::accumulate::CloudPiece;
use crate::capture::extract_account::{TopicSeen, cloud_account, image_account};
use crate::capture::extract_assembly::Assembly;
use crate::capture::extract_job::{Job, Kind, capture_dir, create_dir, finish_rest};
use crate::capture::extract_options::{ExtractError, ExtractOptions};
use crate::capture::meta::{CaptureImage, CaptureImageSource};
use crate::capture::pairing::{
    CloudSpan, PairingOptions, Stamped, plan_cloud_captures, plan_image_captures,
};
use crate::io::ros::{MsgError, SensorKind, SensorMsg, TopicDecoder};
use crate::io::{
    BagMessages, IoError, McapMessages, RawMessage, ReadOptions, SkipReport, mcap_topics,
    message_error, read_mcap, read_rosbag, rosbag_topics, write_image,
};

/// An MCAP or bag message stream.
enum Messages {
    Mcap(Box<McapMessages>),
    Bag(Box<BagMessages>),
}

impl Messages {
    fn open(kind: Kind, path: &Path, topics: &[String], skip_bad: bool) -> Result<Self, IoError> {
        let o = ReadOptions { skip_bad };
        Ok(if kind == Kind::Bag {
            Self::Bag(Box::new(read_rosbag(path, Some(topics), o)?))
        } else {
            Self::Mcap(Box::new(read_mcap(path, Some(topics), o)?))
        })
    }

    fn report(&self) -> &SkipReport {
        match self {
            Self::Mcap(m) => &m.report,
            Self::Bag(b) => &b.report,
        }
    }
}

impl Iterator for Messages {
    type Item = Result<RawMessage, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Self::Mcap(m) => m.next(),
            Self::Bag(b) => b.next(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Left,
    Right,
    Cloud,
}

/// The roles' topics and their decoders.
struct Topics {
    names: Vec<(Role, String)>,
    decoders: HashMap<String, TopicDecoder>,
    counts: [u64; 3],
    format: &'static str,
    path: PathBuf,
    skip_bad: bool,
}

impl Topics {
    fn role(&self, topic: &str) -> Option<Role> {
        self.names.iter().find(|(_, n)| n == topic).map(|(r, _)| *r)
    }

    /// The message's role and ordinal (counted whether it decodes or not).
    fn next_ordinal(&mut self, msg: &RawMessage) -> Option<(Role, u64)> {
        let role = self.role(&msg.topic.name)?;
        let slot = self.counts.get_mut(role as usize)?;
        let o = *slot;
        *slot += 1;
        Some((role, o))
    }

    fn decoder(&mut self, msg: &RawMessage) -> Result<&TopicDecoder, IoError> {
        let name = &msg.topic.name;
        if !self.decoders.contains_key(name) {
            let d = msg
                .topic
                .decoder()
                .map_err(|e| message_error(self.format, &self.path, msg, &e))?;
            self.decoders.insert(name.clone(), d);
        }
        self.decoders.get(name).ok_or_else(|| {
            IoError::format(
                self.format,
                &self.path,
                None,
                format!("no decoder for {name}"),
            )
        })
    }

    /// Decodes `msg` with `f`; a failure is an error, or with `skip_bad` a skip (`Ok(None)`).
    fn decode<T>(
        &mut self,
        msg: &RawMessage,
        report: &mut SkipReport,
        f: impl FnOnce(&TopicDecoder, &[u8], &Path) -> Result<T, MsgError>,
    ) -> Result<Option<T>, IoError> {
        let path = self.path.clone();
        let (format, skip_bad) = (self.format, self.skip_bad);
        let d = self.decoder(msg)?;
        match f(d, &msg.data, &path) {
            Ok(v) => Ok(Some(v)),
            Err(e) => {
                let err = message_error(format, &path, msg, &e);
                if skip_bad {
                    report.skip(err.to_string());
                    Ok(None)
                } else {
                    Err(err)
                }
            }
        }
    }
}

fn check_topics(
    path: &Path,
    kind: Kind,
    names: &[(Role, String)],
) -> Result<HashMap<String, String>, ExtractError> {
    let listed = if kind == Kind::Bag {
        rosbag_topics(path)?
    } else {
        mcap_topics(path)?
    };
    let types: HashMap<String, String> = listed
        .iter()
        .map(|t| (t.name.clone(), t.type_name.clone()))
        .collect();
    for (role, name) in names {
        let Some(type_name) = types.get(name) else {
            let mut available: Vec<&str> = listed.iter().map(|t| t.name.as_str()).collect();
            available.sort_unstable();
            return Err(ExtractError::MissingTopic {
                topic: name.clone(),
                available: available.join(", "),
                path: path.into(),
            });
        };
        let kind = SensorKind::of_type(type_name);
        let (ok, role_name, want) = match role {
            Role::Left | Role::Right => (
                matches!(kind, Some(SensorKind::Image | SensorKind::CompressedImage)),
                if *role == Role::Left { "left" } else { "right" },
                "sensor_msgs/Image or sensor_msgs/CompressedImage",
            ),
            Role::Cloud => (
                matches!(
                    kind,
                    Some(SensorKind::PointCloud2 | SensorKind::LivoxCustom)
                ),
                "cloud",
                "sensor_msgs/PointCloud2 or a Livox CustomMsg",
            ),
        };
        if !ok {
            return Err(ExtractError::WrongType {
                topic: name.clone(),
                type_name: type_name.clone(),
                role: role_name,
                want,
                path: path.into(),
            });
        }
    }
    Ok(types)
}

fn role_names(opts: &ExtractOptions) -> Result<Vec<(Role, String)>, ExtractError> {
    let bad = |reason: &str| {
        Err(ExtractError::BadOptions {
            reason: reason.into(),
        })
    };
    let Some(cloud) = opts.cloud_topic.clone() else {
        return bad("--cloud-topic is needed for an MCAP file or a bag");
    };
    let mut names = vec![(Role::Cloud, cloud)];
    if !opts.cloud_only {
        let Some(left) = opts.left_topic.clone() else {
            return bad("--left-topic is needed (or --cloud-only)");
        };
        names.push((Role::Left, left));
        if let Some(r) = &opts.right_topic {
            names.push((Role::Right, r.clone()));
        }
    }
    let mut seen = HashSet::new();
    for (_, n) in &names {
        if !seen.insert(n.as_str()) {
            return bad(&format!("topic {n} is given for two roles"));
        }
    }
    Ok(names)
}

fn file_len(path: &Path) -> Result<u64, IoError> {
    Ok(std::fs::metadata(path)
        .map_err(|e| IoError::os("read", path, e))?
        .len())
}

pub(super) fn extract_recording(
    job: &mut Job,
    kind: Kind,
    pairing: &PairingOptions,
) -> Result<(), ExtractError> {
    let path = job.input;
    job.format = if kind == Kind::Bag { "bag" } else { "mcap" };
    job.report.format = job.format.into();
    let names = role_names(job.opts)?;
    let types = check_topics(path, kind, &names)?;
    let topic_list: Vec<String> = names.iter().map(|(_, n)| n.clone()).collect();
    let len = file_len(path)?;
    let container = if kind == Kind::Bag {
        crate::io::ROSBAG_FORMAT
    } else {
        crate::io::MCAP_FORMAT
    };
    let mut topics = Topics {
        names: names.clone(),
        decoders: HashMap::new(),
        counts: [0; 3],
        format: container,
        path: path.to_path_buf(),
        skip_bad: job.opts.skip_bad,
    };

    // Pass 1: header stamps.
    let (mut left, mut right, mut clouds) = (Vec::new(), Vec::new(), Vec::new());
    let mut skips = SkipReport::default();
    let mut bad_headers = [0_u64; 3];
    let mut stream = Messages::open(kind, path, &topic_list, job.opts.skip_bad)?;
    for msg in stream.by_ref() {
        let msg = msg?;
        let Some((role, ordinal)) = topics.next_ordinal(&msg) else {
            continue;
        };
        let stamp = topics.decode(&msg, &mut skips, |d, data, _| {
            let v = d.decode(data)?;
            Ok(v.header()?.stamp.ns())
        })?;
        job.tick(1, msg.file_offset, len);
        let Some(stamp_ns) = stamp else {
            if let Some(n) = bad_headers.get_mut(role as usize) {
                *n += 1;
            }
            continue;
        };
        let s = Stamped { stamp_ns, ordinal };
        match role {
            Role::Left => left.push(s),
            Role::Right => right.push(s),
            Role::Cloud => clouds.push(CloudSpan {
                ordinal,
                start_ns: stamp_ns,
                end_ns: stamp_ns,
            }),
        }
    }
    job.report.absorb(&skips);
    job.report.absorb(stream.report());
    let counts = topics.counts;
    job.report.left_messages = counts[Role::Left as usize];
    job.report.right_messages = counts[Role::Right as usize];
    job.report.cloud_messages = counts[Role::Cloud as usize];
    let plan = if job.opts.cloud_only {
        plan_cloud_captures(&clouds, pairing)
    } else {
        plan_image_captures(
            &left,
            job.opts.right_topic.as_ref().map(|_| right.as_slice()),
            &clouds,
            pairing,
        )
    };
    job.report.unpaired_left = plan.unpaired_left;
    job.report.unpaired_right = plan.unpaired_right;
    job.report.thinned = plan.thinned;
    if !pairing.keep_empty {
        job.report.empty_windows_skipped = plan.empty_windows;
    }
    if plan.captures.is_empty() {
        return Err(ExtractError::NoCaptures {
            reason: format!(
                "{} left, {} right and {} cloud messages, {} left images unpaired within \
                 {} ms, {} windows without a cloud",
                left.len(),
                right.len(),
                clouds.len(),
                plan.unpaired_left,
                job.opts.max_skew_ms,
                plan.empty_windows
            ),
            path: path.into(),
        });
    }

    // Pass 2: decode and write.
    let name_of = |role: Role| {
        names
            .iter()
            .find(|(r, _)| *r == role)
            .map(|(_, n)| n.clone())
            .unwrap_or_default()
    };
    let cloud_topic = name_of(Role::Cloud);
    let cloud_type = types.get(&cloud_topic).cloned().unwrap_or_default();
    let mut a = Assembly::new(plan);
    topics.counts = [0; 3];
    let mut skips = SkipReport::default();
    let mut stream = Messages::open(kind, path, &topic_list, job.opts.skip_bad)?;
    for msg in stream.by_ref() {
        let msg = msg?;
        let Some((role, ordinal)) = topics.next_ordinal(&msg) else {
            continue;
        };
        job.tick(2, msg.file_offset, len);
        let touched = match role {
            Role::Left | Role::Right => {
                let map = if role == Role::Left {
                    &a.left_of
                } else {
                    &a.right_of
                };
                let Some(&k) = map.get(&ordinal) else {
                    continue;
                };
                let topic = msg.topic.name.clone();
                let image = topics.decode(&msg, &mut skips, |d, data, src| {
                    match d.decode_sensor(data, src, &topic)? {
                        SensorMsg::Image(h, img) => Ok((h.stamp.ns(), img)),
                        _ => Err(MsgError::Invalid("not an image".into())),
                    }
                })?;
                let Some((stamp_ns, img)) = image else {
                    a.drop_capture(k);
                    if let Some(b) = a.bad_images.get_mut(usize::from(role == Role::Right)) {
                        b.insert(ordinal);
                    }
                    job.report.captures_dropped += 1;
                    // The other image may be written already: leave no half capture.
                    let dir = capture_dir(job.out, k);
                    if dir.exists() {
                        std::fs::remove_dir_all(&dir)
                            .map_err(|e| IoError::os("remove", &dir, e))?;
                    }
                    continue;
                };
                let file = if role == Role::Left {
                    "left.png"
                } else {
                    "right.png"
                };
                let dir = capture_dir(job.out, k);
                create_dir(&dir)?;
                write_image(&dir.join(file), &img)?;
                let src = (
                    CaptureImage {
                        file: file.into(),
                        stamp_ns,
                        size_px: [img.width(), img.height()],
                    },
                    CaptureImageSource {
                        topic: msg.topic.name.clone(),
                        type_name: msg.topic.type_name.clone(),
                        message_index: ordinal,
                    },
                );
                if let Some(p) = a.pending.get_mut(k) {
                    if role == Role::Left {
                        p.left = Some(src);
                    } else {
                        p.right = Some(src);
                    }
                }
                vec![k]
            }
            Role::Cloud => {
                if !a.cloud_of.contains_key(&ordinal) {
                    continue;
                }
                let topic = msg.topic.name.clone();
                let piece = topics.decode(&msg, &mut skips, |d, data, src| {
                    match d.decode_sensor(data, src, &topic)? {
                        SensorMsg::Cloud(h, c) => Ok(CloudPiece::from_cloud(&c, h.stamp.ns())),
                        SensorMsg::Livox(scan) => Ok(CloudPiece::from_livox(&scan)),
                        _ => Err(MsgError::Invalid("not a point cloud".into())),
                    }
                })?;
                a.add_cloud(ordinal, piece.map(Arc::new))
            }
        };
        for k in touched {
            job.finish_if_complete(&mut a, k, Some(&cloud_topic), &cloud_type)?;
        }
    }
    // The container's own report was taken in pass 1, which met the same bytes.
    job.report.absorb(&skips);
    finish_rest(job, &mut a, Some(&cloud_topic), &cloud_type)?;
    let seen = |role: Role| TopicSeen {
        topic: names
            .iter()
            .find(|(r, _)| *r == role)
            .map(|(_, n)| n.as_str()),
        messages: counts[role as usize],
        bad: bad_headers[role as usize],
    };
    let keep_empty = pairing.keep_empty;
    if !job.opts.cloud_only {
        job.report
            .topics
            .push(image_account(&a, 0, &seen(Role::Left), keep_empty));
        if job.opts.right_topic.is_some() {
            job.report
                .topics
                .push(image_account(&a, 1, &seen(Role::Right), keep_empty));
        }
    }
    let cloud = cloud_account(&a, &seen(Role::Cloud), job.opts.cloud_only, pairing);
    job.report.topics.push(cloud);
    Ok(())
}
