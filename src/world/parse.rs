//! World TOML → [`World`]: serde with `deny_unknown_fields`, every value [`Spanned`] so
//! each error maps to its 1-based line and names its item.

use super::truss::{self, RawMember, RawNode};
use super::{
    Climb, ClimbStep, Foothold, Gripper, Pole, PoleShape, RobotConfig, RobotSource, Step, World,
    WorldError, grasp_frame,
};
use nalgebra::{Point3, Unit, Vector3};
use serde::Deserialize;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    name: Spanned<String>,
    /// A model name or path, or a `[robot]` table ([`RawRobotTable`]).
    robot: Spanned<toml::Value>,
    #[serde(default)]
    poles: Vec<Spanned<RawPole>>,
    #[serde(default)]
    nodes: Vec<Spanned<RawNode>>,
    #[serde(default)]
    members: Vec<Spanned<RawMember>>,
    #[serde(default)]
    footholds: Vec<Spanned<RawFoothold>>,
    #[serde(default)]
    steps: Vec<Spanned<RawStep>>,
    #[serde(default)]
    climbs: Vec<Spanned<RawClimb>>,
}

/// The `[robot]` table. Read from a `toml::Value`, so without spans: its errors name the
/// table's line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobotTable {
    model: String,
    grasp_frames: Option<[String; 2]>,
    #[serde(default)]
    hold: std::collections::BTreeMap<String, f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPole {
    id: Spanned<String>,
    shape: Spanned<String>,
    p0: Spanned<[f64; 3]>,
    dir: Spanned<[f64; 3]>,
    length: Spanned<f64>,
    size: Spanned<f64>,
    roll_deg: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFoothold {
    id: Spanned<String>,
    pole: Spanned<String>,
    t: Spanned<f64>,
    gamma_deg: Spanned<f64>,
    flip: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    id: Spanned<String>,
    base: Spanned<String>,
    from: Spanned<String>,
    to: Spanned<String>,
    base_gripper: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawClimb {
    id: Spanned<String>,
    base_gripper: Option<Spanned<String>>,
    steps: Spanned<Vec<[Spanned<String>; 3]>>,
}

/// Only the items' spans and ids, read leniently, to name the item a serde error falls in.
#[derive(Deserialize, Default)]
#[serde(default)]
struct Skeleton {
    poles: Vec<Spanned<Ident>>,
    nodes: Vec<Spanned<Ident>>,
    members: Vec<Spanned<Ident>>,
    footholds: Vec<Spanned<Ident>>,
    steps: Vec<Spanned<Ident>>,
    climbs: Vec<Spanned<Ident>>,
}

#[derive(Deserialize)]
struct Ident {
    id: Option<toml::Value>,
}

/// The file being parsed: turns byte spans into lines and builds errors.
pub(super) struct Source<'a> {
    text: &'a str,
    path: &'a str,
    /// Byte offset of every newline, ascending: a line lookup is a binary search, not a
    /// scan of the text (a scan per item would make parsing quadratic in the items).
    newlines: Vec<usize>,
}

impl<'a> Source<'a> {
    fn new(text: &'a str, path: &'a str) -> Source<'a> {
        let newlines = text.match_indices('\n').map(|(i, _)| i).collect();
        Source {
            text,
            path,
            newlines,
        }
    }

    /// The 1-based line of byte `offset`.
    pub(super) fn line(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.newlines.partition_point(|&i| i < end)
    }

    pub(super) fn error(&self, span: Range<usize>, item: &str, message: String) -> WorldError {
        WorldError {
            file: self.path.to_string(),
            line: self.line(span.start),
            item: item.to_string(),
            message,
        }
    }

    /// A toml/serde error, attributed to the innermost item its span falls in.
    fn toml_error(&self, e: &toml::de::Error, items: &[(Range<usize>, String)]) -> WorldError {
        let span = e.span().unwrap_or(0..0);
        let item = items
            .iter()
            .filter(|(s, _)| s.start <= span.start && span.start < s.end.max(s.start + 1))
            .min_by_key(|(s, _)| s.end - s.start)
            .map_or("world", |(_, name)| name);
        let message = e.message().trim().replace('\n', "; ");
        let message = match message.strip_prefix("unknown field") {
            Some(rest) => format!("unknown key{rest}"),
            None => match message.strip_prefix("missing field") {
                Some(rest) => format!("missing key{rest}"),
                None => message,
            },
        };
        self.error(span, item, message)
    }
}

/// `pole "A"`, or `pole #2` (1-based) when the item has no usable id.
pub(super) fn item_name(kind: &str, index: usize, id: Option<&str>) -> String {
    match id {
        Some(id) if !id.is_empty() => format!("{kind} {id:?}"),
        _ => format!("{kind} #{}", index + 1),
    }
}

/// Names and spans of every item, for attributing serde errors; empty if even the lenient
/// read fails (the error is then the whole world's).
fn item_spans(text: &str) -> Vec<(Range<usize>, String)> {
    let skeleton: Skeleton = toml::from_str(text).unwrap_or_default();
    let kinds = [
        ("pole", &skeleton.poles),
        ("node", &skeleton.nodes),
        ("member", &skeleton.members),
        ("foothold", &skeleton.footholds),
        ("step", &skeleton.steps),
        ("climb", &skeleton.climbs),
    ];
    kinds
        .into_iter()
        .flat_map(|(kind, items)| {
            items.iter().enumerate().map(move |(i, item)| {
                let id = item.get_ref().id.as_ref().and_then(|v| v.as_str());
                (item.span(), item_name(kind, i, id))
            })
        })
        .collect()
}

pub(super) fn parse(text: &str, path: &str, base_dir: &Path) -> Result<World, WorldError> {
    let src = Source::new(text, path);
    // The text is parsed once; only a failure is parsed again, to tell a syntax error from
    // a schema one (a second parse of a valid file would double the cost of loading it).
    let raw: RawWorld = match toml::from_str(text) {
        Ok(raw) => raw,
        Err(e) => {
            if let Err(syntax) = text.parse::<toml::Table>() {
                let mut err = src.toml_error(&syntax, &[]);
                err.message = format!("TOML syntax: {}", err.message);
                return Err(err);
            }
            return Err(src.toml_error(&e, &item_spans(text)));
        }
    };

    let (robot, robot_config) = robot_table(&src, &raw.robot, base_dir)?;
    // Pole and member ids share one namespace: a member is a pole.
    let mut pole_ids = HashMap::new();
    let mut poles = poles(&src, &raw.poles, &mut pole_ids)?;
    let members = truss::members(&src, &raw.nodes, &raw.members, &poles, &mut pole_ids)?;
    poles.extend(members);
    let footholds = footholds(&src, &raw.footholds, &poles)?;
    let index = FootholdIndex::new(&footholds);
    let steps = steps(&src, &raw.steps, &index)?;
    let climbs = climbs(&src, &raw.climbs, &index)?;
    Ok(World {
        name: raw.name.into_inner(),
        robot,
        robot_config,
        poles,
        footholds,
        steps,
        climbs,
        path: path.to_string(),
        text: text.to_string(),
    })
}

/// `robot = "…"` or the `[robot]` table: the model and its grasp frames and held joints.
fn robot_table(
    src: &Source,
    robot: &Spanned<toml::Value>,
    base_dir: &Path,
) -> Result<(RobotSource, RobotConfig), WorldError> {
    let error = |message: String| src.error(robot.span(), "world", message);
    let table: RawRobotTable = match robot.get_ref() {
        toml::Value::String(model) => RawRobotTable {
            model: model.clone(),
            grasp_frames: None,
            hold: Default::default(),
        },
        toml::Value::Table(t) => {
            toml::Value::Table(t.clone())
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let message = e.message().trim().replace('\n', "; ");
                    let message = message.replace("unknown field", "unknown key");
                    error(format!(
                        "[robot]: {}",
                        message.replace("missing field", "missing key")
                    ))
                })?
        }
        other => {
            return Err(error(format!(
                "robot must be a model name or path, or a [robot] table (got a {})",
                other.type_str()
            )));
        }
    };
    let source = robot_source(src, robot.span(), &table.model, base_dir)?;
    let mut config = RobotConfig::default();
    if let Some(frames) = table.grasp_frames {
        if frames[0] == frames[1] || frames.iter().any(String::is_empty) {
            return Err(error(format!(
                "[robot]: grasp_frames must name two different links (got {frames:?})"
            )));
        }
        config.grasp_frames = frames;
    }
    for (joint, value) in table.hold {
        if !value.is_finite() {
            return Err(error(format!(
                "[robot]: hold {joint} = {value} is not finite"
            )));
        }
        config.hold.push((joint, value));
    }
    Ok((source, config))
}

fn robot_source(
    src: &Source,
    span: Range<usize>,
    name: &String,
    base_dir: &Path,
) -> Result<RobotSource, WorldError> {
    if name == "climbot5d" || name == "climbot6d" {
        return Ok(RobotSource::Builtin(name.clone()));
    }
    if !name.ends_with(".urdf") {
        return Err(src.error(
            span,
            "world",
            format!(
                "robot {name:?} is unknown (expected \"climbot5d\", \"climbot6d\" or a path ending in .urdf)"
            ),
        ));
    }
    let file = base_dir.join(name);
    if !file.is_file() {
        return Err(src.error(
            span,
            "world",
            format!(
                "robot file {name:?} does not exist (looked for {})",
                file.display()
            ),
        ));
    }
    Ok(RobotSource::File(file))
}

/// Rejects empty and duplicate ids; `seen` maps ids to the line they were first defined on.
pub(super) fn check_id(
    src: &Source,
    id: &Spanned<String>,
    item: &str,
    seen: &mut HashMap<String, usize>,
) -> Result<(), WorldError> {
    if id.get_ref().is_empty() {
        return Err(src.error(id.span(), item, "id must not be empty".into()));
    }
    let line = src.line(id.span().start);
    if let Some(first) = seen.insert(id.get_ref().clone(), line) {
        return Err(src.error(
            id.span(),
            item,
            format!(
                "duplicate id {:?} (first defined on line {first})",
                id.get_ref()
            ),
        ));
    }
    Ok(())
}

pub(super) fn finite(
    src: &Source,
    v: &Spanned<f64>,
    key: &str,
    item: &str,
) -> Result<f64, WorldError> {
    let x = *v.get_ref();
    if x.is_finite() {
        Ok(x)
    } else {
        Err(src.error(v.span(), item, format!("{key} = {x:?} is not finite")))
    }
}

pub(super) fn finite3(
    src: &Source,
    v: &Spanned<[f64; 3]>,
    key: &str,
    item: &str,
) -> Result<Vector3<f64>, WorldError> {
    let a = *v.get_ref();
    if a.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(a))
    } else {
        Err(src.error(v.span(), item, format!("{key} = {a:?} is not finite")))
    }
}

pub(super) fn positive(
    src: &Source,
    v: &Spanned<f64>,
    key: &str,
    item: &str,
) -> Result<f64, WorldError> {
    let x = finite(src, v, key, item)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(src.error(v.span(), item, format!("{key} = {x:?} must be positive")))
    }
}

/// The largest coordinate, pole length or pole size (m) of a world. rapier's f32 resolves
/// 0.06 mm at 1 km and 1 mm at 10 km, against contacts judged at depth 0; far past it the
/// planner's f64 segment distances lose their precision too (a 1e30 m pole).
pub const MAX_EXTENT_M: f64 = 1000.0;

fn poles(
    src: &Source,
    raw: &[Spanned<RawPole>],
    seen: &mut HashMap<String, usize>,
) -> Result<Vec<Pole>, WorldError> {
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("pole", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, seen)?;
        let (shape, roll) = section(src, &r.shape, &r.roll_deg, &item)?;
        let p0 = finite3(src, &r.p0, "p0", &item)?;
        let d = finite3(src, &r.dir, "dir", &item)?;
        // Scaling by the largest component first keeps the norm finite for any finite dir.
        let scale = d.amax();
        if scale == 0.0 {
            return Err(src.error(r.dir.span(), &item, "dir is a zero vector".into()));
        }
        let dir = Unit::new_normalize(d / scale);
        let length = positive(src, &r.length, "length", &item)?;
        let size = positive(src, &r.size, "size", &item)?;
        let reach = p0.amax().max((p0 + dir.into_inner() * length).amax());
        if reach.max(size) > MAX_EXTENT_M {
            let span = if size > MAX_EXTENT_M {
                r.size.span()
            } else if p0.amax() > MAX_EXTENT_M {
                r.p0.span()
            } else {
                r.length.span()
            };
            return Err(src.error(span, &item, too_far("pole", reach, size)));
        }
        out.push(Pole {
            id: r.id.get_ref().clone(),
            shape,
            p0: Point3::from(p0),
            dir,
            length,
            size,
            roll,
            line: src.line(spanned.span().start),
        });
    }
    Ok(out)
}

/// The message for a pole or member (`kind`) beyond [`MAX_EXTENT_M`].
pub(super) fn too_far(kind: &str, reach: f64, size: f64) -> String {
    format!(
        "the {kind} reaches {reach:?} m along an axis and is {size:?} m thick: a world lies within {MAX_EXTENT_M} m of its origin (rapier simulates in f32, 0.06 mm steps at 1 km)"
    )
}

/// A pole's or member's cross-section: its shape, and the roll (radians) a square one may
/// have.
pub(super) fn section(
    src: &Source,
    shape: &Spanned<String>,
    roll_deg: &Option<Spanned<f64>>,
    item: &str,
) -> Result<(PoleShape, f64), WorldError> {
    let shape_value = match shape.get_ref().as_str() {
        "cylinder" => PoleShape::Cylinder,
        "square" => PoleShape::Square,
        other => {
            return Err(src.error(
                shape.span(),
                item,
                format!("shape {other:?} is unknown (expected \"cylinder\" or \"square\")"),
            ));
        }
    };
    let roll = match (roll_deg, shape_value) {
        (None, _) => 0.0,
        (Some(roll), PoleShape::Square) => finite(src, roll, "roll_deg", item)?.to_radians(),
        (Some(roll), PoleShape::Cylinder) => {
            return Err(src.error(
                roll.span(),
                item,
                "roll_deg given for a cylinder: only square poles have a roll".into(),
            ));
        }
    };
    Ok((shape_value, roll))
}

fn footholds(
    src: &Source,
    raw: &[Spanned<RawFoothold>],
    poles: &[Pole],
) -> Result<Vec<Foothold>, WorldError> {
    let mut seen = HashMap::new();
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("foothold", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, &mut seen)?;
        let pole_id = r.pole.get_ref();
        let pole_index = poles.iter().position(|p| &p.id == pole_id).ok_or_else(|| {
            src.error(
                r.pole.span(),
                &item,
                format!("pole {pole_id:?} does not exist"),
            )
        })?;
        let pole = &poles[pole_index];
        let t = finite(src, &r.t, "t", &item)?;
        if !(0.0..=pole.length).contains(&t) {
            return Err(src.error(
                r.t.span(),
                &item,
                format!(
                    "t = {t:?} is outside pole {pole_id:?} (length {:?})",
                    pole.length
                ),
            ));
        }
        let gamma = finite(src, &r.gamma_deg, "gamma_deg", &item)?.to_radians();
        let flip = r.flip.unwrap_or(false);
        let n = if flip { -pole.dir } else { pole.dir };
        out.push(Foothold {
            id: r.id.get_ref().clone(),
            pole: pole_index,
            t,
            gamma,
            flip,
            frame: grasp_frame(&pole.point(t), &n, gamma),
            line: src.line(spanned.span().start),
        });
    }
    Ok(out)
}

/// Foothold ids → indices, resolving references with errors at the referring value.
struct FootholdIndex<'a>(HashMap<&'a str, usize>);

impl<'a> FootholdIndex<'a> {
    fn new(footholds: &'a [Foothold]) -> Self {
        FootholdIndex(
            footholds
                .iter()
                .enumerate()
                .map(|(i, f)| (f.id.as_str(), i))
                .collect(),
        )
    }

    fn get(&self, src: &Source, id: &Spanned<String>, item: &str) -> Result<usize, WorldError> {
        self.0.get(id.get_ref().as_str()).copied().ok_or_else(|| {
            src.error(
                id.span(),
                item,
                format!("foothold {:?} does not exist", id.get_ref()),
            )
        })
    }

    /// base, from, to: three existing, distinct footholds; a repeat is reported at its
    /// second occurrence.
    fn triple(
        &self,
        src: &Source,
        ids: [&Spanned<String>; 3],
        item: &str,
    ) -> Result<[usize; 3], WorldError> {
        let [b, f, t] = ids.map(|id| self.get(src, id, item));
        let (b, f, t) = (b?, f?, t?);
        let repeat = if b == f {
            Some(ids[1])
        } else if b == t || f == t {
            Some(ids[2])
        } else {
            None
        };
        if let Some(at) = repeat {
            let [b, f, t] = ids.map(|id| id.get_ref());
            return Err(src.error(
                at.span(),
                item,
                format!(
                    "base, from and to must be three distinct footholds (got {b:?}, {f:?}, {t:?})"
                ),
            ));
        }
        Ok([b, f, t])
    }
}

fn gripper(
    src: &Source,
    value: &Option<Spanned<String>>,
    item: &str,
) -> Result<Gripper, WorldError> {
    match value {
        None => Ok(Gripper::G1),
        Some(v) => match v.get_ref().as_str() {
            "g1" => Ok(Gripper::G1),
            "g2" => Ok(Gripper::G2),
            other => Err(src.error(
                v.span(),
                item,
                format!("base_gripper {other:?} is not \"g1\" or \"g2\""),
            )),
        },
    }
}

fn steps(
    src: &Source,
    raw: &[Spanned<RawStep>],
    index: &FootholdIndex,
) -> Result<Vec<Step>, WorldError> {
    let mut seen = HashMap::new();
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("step", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, &mut seen)?;
        let [base, from, to] = index.triple(src, [&r.base, &r.from, &r.to], &item)?;
        out.push(Step {
            id: r.id.get_ref().clone(),
            base,
            from,
            to,
            base_gripper: gripper(src, &r.base_gripper, &item)?,
            line: src.line(spanned.span().start),
        });
    }
    Ok(out)
}

fn climbs(
    src: &Source,
    raw: &[Spanned<RawClimb>],
    index: &FootholdIndex,
) -> Result<Vec<Climb>, WorldError> {
    let mut seen = HashMap::new();
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("climb", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, &mut seen)?;
        let base_gripper = gripper(src, &r.base_gripper, &item)?;
        if r.steps.get_ref().is_empty() {
            return Err(src.error(r.steps.span(), &item, "has no steps".into()));
        }
        let mut steps = Vec::with_capacity(r.steps.get_ref().len());
        for (k, triple) in r.steps.get_ref().iter().enumerate() {
            let step_item = format!("{item} step {}", k + 1);
            let ids = [&triple[0], &triple[1], &triple[2]];
            let [base, from, to] = index.triple(src, ids, &step_item)?;
            steps.push(ClimbStep { base, from, to });
        }
        out.push(Climb {
            id: r.id.get_ref().clone(),
            base_gripper,
            steps,
            line: src.line(spanned.span().start),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::Source;

    /// The binary search agrees with counting newlines from the start, at every offset
    /// (newlines included, and past the end).
    #[test]
    fn line_of_an_offset_is_one_plus_the_newlines_before_it() {
        let text = "a = 1\n\n[[poles]]\nid = \"A\"\r\n\nlast";
        let src = Source::new(text, "t.toml");
        for offset in 0..text.len() + 3 {
            let end = offset.min(text.len());
            let counted = 1 + text[..end].matches('\n').count();
            assert_eq!(src.line(offset), counted, "offset {offset}");
        }
    }
}
