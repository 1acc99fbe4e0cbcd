//! Loading ground truth and detections for `eval detect` from YOLO txt folders, Pascal VOC XML
//! folders (LabelImg) or COCO JSON, into one [`DetectionSet`].
//!
//! - **Images** are the ground truth's: every label file of a YOLO/VOC folder (an empty file is
//!   an image without objects), every entry of a COCO file's `images` (in id order, as
//!   pycocotools sorts them). Prediction files are paired with them by file stem; a COCO
//!   results file by `image_id`, so it needs a COCO ground truth.
//! - **Classes**: COCO categories in id order; else `--names`; else a `classes.txt` beside the
//!   labels (LabelImg); else the VOC names in sorted order, or the YOLO class numbers.
//!   A YOLO class number `k` is the `k`-th of those names.
//! - **Boxes**: YOLO's normalised boxes are scaled by the image size: `--image-size`, else the
//!   COCO/VOC ground truth's size for that image, else the image file's header (found beside
//!   the labels, or in the `images` folder next to a `labels` folder, as Ultralytics lays them
//!   out). VOC's inclusive corners give `x = xmin`, `w = xmax − xmin` (see
//!   [`lidarstereo::eval::BoxXywh`]).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use super::args::ImageSize;
use super::eval_inputs::{Problems, file_name};
use lidarstereo::eval::{BoxXywh, DetBox, DetectionSet, GtBox, file_stem, pair_by_stem};
use lidarstereo::io::{self, CocoGt};

/// How a class is named by a source.
#[derive(Clone, Debug, PartialEq)]
enum ClassRef {
    /// A YOLO class number.
    Index(u32),
    /// A VOC name.
    Name(String),
    /// A COCO category id.
    Category(u64),
}

/// A box as a source gives it.
#[derive(Clone, Copy, Debug)]
enum RawBox {
    /// Pixels.
    Px(BoxXywh),
    /// YOLO normalised `cx cy w h`.
    Normalised([f64; 4]),
}

/// One object or detection before classes and sizes are resolved.
#[derive(Clone, Debug)]
struct RawObject {
    class: ClassRef,
    bbox: RawBox,
    score: Option<f64>,
    area: Option<f64>,
    iscrowd: bool,
    difficult: bool,
}

/// One image's objects, from one file.
#[derive(Debug)]
struct RawImage {
    stem: String,
    file: PathBuf,
    size: Option<(u32, u32)>,
    objects: Vec<RawObject>,
}

/// A loaded source.
struct Source {
    images: Vec<RawImage>,
    /// The folder (YOLO/VOC), for `classes.txt` and image look-up.
    dir: Option<PathBuf>,
    coco: Option<CocoGt>,
}

/// What [`load`] returns.
pub struct Loaded {
    /// The set to score.
    pub set: DetectionSet,
    /// Class names, by class index.
    pub class_names: Vec<String>,
    /// GT box count per class.
    pub gt_per_class: Vec<usize>,
    /// Detection count per class.
    pub dets_per_class: Vec<usize>,
}

/// The kind of input a path holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Yolo,
    Voc,
    Coco,
}

fn kind_of(path: &Path, flag: &str) -> anyhow::Result<Kind> {
    if path.is_file() {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            return Ok(Kind::Coco);
        }
        bail!(
            "{flag}: {} is a file but not COCO .json; YOLO and VOC labels are given as folders",
            path.display()
        );
    }
    if !path.is_dir() {
        bail!("{flag}: no such file or folder: {}", path.display());
    }
    let xml = io::list_files(path, &["xml"])?;
    let txt: Vec<PathBuf> = io::list_files(path, &["txt"])?
        .into_iter()
        .filter(|p| file_name(p) != "classes.txt")
        .collect();
    match (xml.is_empty(), txt.is_empty()) {
        (false, true) => Ok(Kind::Voc),
        (true, _) => Ok(Kind::Yolo),
        (false, false) => bail!(
            "{flag}: {} holds both .xml (VOC) and .txt (YOLO) label files; keep one kind per folder",
            path.display()
        ),
    }
}

fn read_yolo(dir: &Path) -> anyhow::Result<Source> {
    let mut images = Vec::new();
    for file in io::list_files(dir, &["txt"])? {
        let name = file_name(&file);
        if name == "classes.txt" {
            continue;
        }
        let objects = io::read_yolo_labels(&file)?
            .into_iter()
            .map(|l| RawObject {
                class: ClassRef::Index(l.class),
                bbox: RawBox::Normalised([l.cx, l.cy, l.w, l.h]),
                score: l.confidence,
                area: None,
                iscrowd: false,
                difficult: false,
            })
            .collect();
        images.push(RawImage {
            stem: file_stem(&name).to_owned(),
            file,
            size: None,
            objects,
        });
    }
    Ok(Source {
        images,
        dir: Some(dir.to_owned()),
        coco: None,
    })
}

fn read_voc(dir: &Path) -> anyhow::Result<Source> {
    let mut images = Vec::new();
    for file in io::list_files(dir, &["xml"])? {
        let ann = io::read_voc_xml(&file)?;
        let objects = ann
            .objects
            .into_iter()
            .map(|o| {
                let [x0, y0, x1, y1] = o.bndbox.map(|v| v as f64);
                RawObject {
                    class: ClassRef::Name(o.name),
                    bbox: RawBox::Px(BoxXywh::new(x0, y0, x1 - x0, y1 - y0)),
                    score: o.score,
                    area: None,
                    iscrowd: false,
                    difficult: o.difficult,
                }
            })
            .collect();
        images.push(RawImage {
            stem: file_stem(&file_name(&file)).to_owned(),
            file,
            size: ann.size,
            objects,
        });
    }
    Ok(Source {
        images,
        dir: Some(dir.to_owned()),
        coco: None,
    })
}

fn coco_stem(im: &io::CocoImage) -> String {
    let name = Path::new(&im.file_name)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if name.is_empty() {
        im.id.to_string()
    } else {
        file_stem(&name).to_owned()
    }
}

fn read_coco_gt(path: &Path) -> anyhow::Result<Source> {
    let gt = io::read_coco_gt(path)?;
    let mut order: Vec<&io::CocoImage> = gt.images.iter().collect();
    order.sort_by_key(|i| i.id);
    let index: HashMap<u64, usize> = order.iter().enumerate().map(|(k, i)| (i.id, k)).collect();
    let mut images: Vec<RawImage> = order
        .iter()
        .map(|im| RawImage {
            stem: coco_stem(im),
            file: path.to_owned(),
            size: (im.width > 0 && im.height > 0).then_some((im.width, im.height)),
            objects: Vec::new(),
        })
        .collect();
    for a in &gt.annotations {
        if let Some(im) = index.get(&a.image_id).and_then(|&k| images.get_mut(k)) {
            let [x, y, w, h] = a.bbox;
            im.objects.push(RawObject {
                class: ClassRef::Category(a.category_id),
                bbox: RawBox::Px(BoxXywh::new(x, y, w, h)),
                score: None,
                area: a.area,
                iscrowd: a.iscrowd,
                difficult: false,
            });
        }
    }
    Ok(Source {
        images,
        dir: None,
        coco: Some(gt),
    })
}

fn read_coco_results(path: &Path, gt: &Source) -> anyhow::Result<Source> {
    let Some(coco) = &gt.coco else {
        bail!(
            "--pred {} is a COCO results file: its image ids need a COCO ground-truth file (--gt gt.json)",
            path.display()
        );
    };
    let dets = io::read_coco_results(path)?;
    io::check_coco_results(coco, &dets, path)?;
    let mut ids: Vec<u64> = coco.images.iter().map(|i| i.id).collect();
    ids.sort_unstable();
    let index: HashMap<u64, usize> = ids.iter().enumerate().map(|(k, &id)| (id, k)).collect();
    let mut images: Vec<RawImage> = gt
        .images
        .iter()
        .map(|g| RawImage {
            stem: g.stem.clone(),
            file: path.to_owned(),
            size: g.size,
            objects: Vec::new(),
        })
        .collect();
    for d in dets {
        if let Some(im) = index.get(&d.image_id).and_then(|&k| images.get_mut(k)) {
            let [x, y, w, h] = d.bbox;
            im.objects.push(RawObject {
                class: ClassRef::Category(d.category_id),
                bbox: RawBox::Px(BoxXywh::new(x, y, w, h)),
                score: Some(d.score),
                area: None,
                iscrowd: false,
                difficult: false,
            });
        }
    }
    Ok(Source {
        images,
        dir: None,
        coco: None,
    })
}

/// Resolves class references to indices.
struct Classes {
    names: Vec<String>,
    /// COCO category id → index.
    categories: HashMap<u64, usize>,
    /// Whether the names were given (or come from a file) rather than derived.
    explicit: bool,
}

impl Classes {
    fn build(gt: &Source, pred: &Source, names: Option<&[String]>) -> anyhow::Result<Self> {
        let all = || {
            gt.images
                .iter()
                .chain(&pred.images)
                .flat_map(|i| &i.objects)
        };
        if let Some(coco) = &gt.coco {
            let mut cats: Vec<&io::CocoCategory> = coco.categories.iter().collect();
            cats.sort_by_key(|c| c.id);
            let cat_names: Vec<String> = cats.iter().map(|c| c.name.clone()).collect();
            if let Some(n) = names
                && n != cat_names.as_slice()
            {
                bail!(
                    "--names {} differs from the COCO categories in id order: {}",
                    n.join(","),
                    cat_names.join(",")
                );
            }
            return Ok(Self {
                categories: cats.iter().enumerate().map(|(k, c)| (c.id, k)).collect(),
                names: cat_names,
                explicit: true,
            });
        }
        let from_file = [&gt.dir, &pred.dir]
            .into_iter()
            .flatten()
            .map(|d| d.join("classes.txt"))
            .find(|p| p.is_file());
        let given = match (names, from_file) {
            (Some(n), _) => Some(n.to_vec()),
            (None, Some(file)) => Some(io::read_class_names(&file)?),
            (None, None) => None,
        };
        if let Some(names) = given {
            return Ok(Self {
                names,
                categories: HashMap::new(),
                explicit: true,
            });
        }
        let has_index = all().any(|o| matches!(o.class, ClassRef::Index(_)));
        let mut voc: Vec<String> = all()
            .filter_map(|o| match &o.class {
                ClassRef::Name(n) => Some(n.clone()),
                _ => None,
            })
            .collect();
        voc.sort();
        voc.dedup();
        if has_index && !voc.is_empty() {
            bail!(
                "YOLO class numbers and VOC class names can only be matched through --names (e.g. --names kiwi,calyx)"
            );
        }
        let names = if has_index {
            let max = all()
                .filter_map(|o| match o.class {
                    ClassRef::Index(k) => Some(k),
                    _ => None,
                })
                .max()
                .unwrap_or(0);
            (0..=max).map(|k| k.to_string()).collect()
        } else {
            voc
        };
        Ok(Self {
            names,
            categories: HashMap::new(),
            explicit: false,
        })
    }

    fn index(&self, c: &ClassRef, file: &Path) -> anyhow::Result<usize> {
        let found = match c {
            ClassRef::Index(k) => Some(*k as usize).filter(|&k| k < self.names.len()),
            ClassRef::Name(n) => self.names.iter().position(|m| m == n),
            ClassRef::Category(id) => self.categories.get(id).copied(),
        };
        found.with_context(|| {
            let what = match c {
                ClassRef::Index(k) => format!("class {k}"),
                ClassRef::Name(n) => format!("class `{n}`"),
                ClassRef::Category(id) => format!("category {id}"),
            };
            let src = if self.explicit {
                "the class names"
            } else {
                "the ground truth's classes"
            };
            format!(
                "{what} is not among {src} ({}): {}",
                self.names.join(","),
                file.display()
            )
        })
    }
}

/// Finds an image's size for YOLO's normalised boxes.
struct Sizes<'a> {
    fixed: Option<ImageSize>,
    from_gt: HashMap<&'a str, (u32, u32)>,
    dirs: Vec<PathBuf>,
    cache: HashMap<String, (u32, u32)>,
}

impl<'a> Sizes<'a> {
    fn new(fixed: Option<ImageSize>, gt: &'a Source, pred: &Source) -> Self {
        let mut dirs = Vec::new();
        for d in [&gt.dir, &pred.dir].into_iter().flatten() {
            dirs.push(d.clone());
            // Ultralytics: …/labels/<split> beside …/images/<split>.
            let comps: Vec<_> = d.components().collect();
            if let Some(i) = comps.iter().rposition(|c| c.as_os_str() == "labels") {
                let mut p = PathBuf::new();
                for (k, c) in comps.iter().enumerate() {
                    p.push(if k == i {
                        std::path::Component::Normal("images".as_ref())
                    } else {
                        *c
                    });
                }
                dirs.push(p);
            }
            if let Some(parent) = d.parent() {
                dirs.push(parent.join("images"));
            }
        }
        Self {
            fixed,
            from_gt: gt
                .images
                .iter()
                .filter_map(|i| i.size.map(|s| (i.stem.as_str(), s)))
                .collect(),
            dirs,
            cache: HashMap::new(),
        }
    }

    fn get(
        &mut self,
        stem: &str,
        own: Option<(u32, u32)>,
        file: &Path,
    ) -> anyhow::Result<(u32, u32)> {
        if let Some(s) = self.fixed {
            return Ok((s.width, s.height));
        }
        if let Some(s) = own.or_else(|| self.from_gt.get(stem).copied()) {
            return Ok(s);
        }
        if let Some(s) = self.cache.get(stem) {
            return Ok(*s);
        }
        for d in &self.dirs {
            for ext in ["png", "jpg", "jpeg", "PNG", "JPG", "JPEG"] {
                let p = d.join(format!("{stem}.{ext}"));
                if p.is_file() {
                    let s = io::read_image_size(&p)?;
                    self.cache.insert(stem.to_owned(), s);
                    return Ok(s);
                }
            }
        }
        bail!(
            "the size of image `{stem}` is needed to scale YOLO boxes ({}) but no {stem}.png/.jpg \
             was found in {}; pass --image-size WxH",
            file.display(),
            self.dirs
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

fn to_px(raw: RawBox, sizes: &mut Sizes<'_>, im: &RawImage) -> anyhow::Result<BoxXywh> {
    Ok(match raw {
        RawBox::Px(b) => b,
        RawBox::Normalised([cx, cy, w, h]) => {
            let (iw, ih) = sizes.get(&im.stem, im.size, &im.file)?;
            let l = io::YoloLabel {
                class: 0,
                cx,
                cy,
                w,
                h,
                confidence: None,
            };
            let [x, y, bw, bh] = l.to_xywh_px(iw, ih);
            BoxXywh::new(x, y, bw, bh)
        }
    })
}

/// Loads `gt` and `pred` into one set; unpaired prediction files and GT without predictions go
/// to `problems` (GT images without a prediction file count as having no detections).
///
/// # Errors
/// Unreadable or malformed files, unknown classes, images whose size cannot be found,
/// prediction files without confidences.
pub fn load(
    gt_path: &Path,
    pred_path: &Path,
    names: Option<&[String]>,
    image_size: Option<ImageSize>,
    problems: &mut Problems,
) -> anyhow::Result<Loaded> {
    let gt = match kind_of(gt_path, "--gt")? {
        Kind::Yolo => read_yolo(gt_path)?,
        Kind::Voc => read_voc(gt_path)?,
        Kind::Coco => read_coco_gt(gt_path)?,
    };
    let pred = match kind_of(pred_path, "--pred")? {
        Kind::Yolo => read_yolo(pred_path)?,
        Kind::Voc => read_voc(pred_path)?,
        Kind::Coco => read_coco_results(pred_path, &gt)?,
    };
    if gt.images.is_empty() {
        bail!("--gt {} holds no label files", gt_path.display());
    }
    let classes = Classes::build(&gt, &pred, names)?;
    let gt_stems: Vec<&str> = gt.images.iter().map(|i| i.stem.as_str()).collect();
    let pred_stems: Vec<&str> = pred.images.iter().map(|i| i.stem.as_str()).collect();
    let pairing = pair_by_stem(&pred_stems, &gt_stems);
    problems.extend("prediction without ground truth", &pairing.only_first);
    problems.extend("ground truth without prediction file", &pairing.only_second);
    problems.extend("stem used by several images", &pairing.ambiguous);
    let mut sizes = Sizes::new(image_size, &gt, &pred);
    let mut set = DetectionSet {
        num_images: gt.images.len(),
        num_classes: classes.names.len(),
        gt: Vec::new(),
        dets: Vec::new(),
    };
    for (image, im) in gt.images.iter().enumerate() {
        for o in &im.objects {
            set.gt.push(GtBox {
                image,
                class: classes.index(&o.class, &im.file)?,
                bbox: to_px(o.bbox, &mut sizes, im)?,
                area: o.area,
                iscrowd: o.iscrowd,
                difficult: o.difficult,
            });
        }
    }
    let by_gt: BTreeMap<usize, usize> = pairing.pairs.iter().map(|&(p, g)| (g, p)).collect();
    for (&image, &p) in &by_gt {
        let Some(im) = pred.images.get(p) else {
            continue;
        };
        for o in &im.objects {
            let score = o.score.with_context(|| {
                format!(
                    "a detection has no confidence (YOLO: 6th column; VOC: <score>): {}",
                    im.file.display()
                )
            })?;
            // Scale by the GT image's size when the prediction carries none.
            let own = im
                .size
                .or_else(|| gt.images.get(image).and_then(|g| g.size));
            let shown = RawImage {
                stem: im.stem.clone(),
                file: im.file.clone(),
                size: own,
                objects: Vec::new(),
            };
            set.dets.push(DetBox {
                image,
                class: classes.index(&o.class, &im.file)?,
                bbox: to_px(o.bbox, &mut sizes, &shown)?,
                score,
            });
        }
    }
    let mut gt_per_class = vec![0; set.num_classes];
    let mut dets_per_class = vec![0; set.num_classes];
    for g in &set.gt {
        if let Some(c) = gt_per_class.get_mut(g.class) {
            *c += 1;
        }
    }
    for d in &set.dets {
        if let Some(c) = dets_per_class.get_mut(d.class) {
            *c += 1;
        }
    }
    Ok(Loaded {
        set,
        class_names: classes.names,
        gt_per_class,
        dets_per_class,
    })
}
