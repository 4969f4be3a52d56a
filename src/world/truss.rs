//! `[[nodes]]` and `[[members]]`: a truss as a structural model describes it. Each member
//! becomes the pole from its `from` node to its `to` node, so everything downstream sees
//! poles only.

use super::parse::{
    MAX_EXTENT_M, Source, check_id, finite3, item_name, positive, section, too_far,
};
use super::{Pole, WorldError};
use nalgebra::{Point3, Unit};
use serde::Deserialize;
use std::collections::HashMap;
use toml::Spanned;

/// Two member ends closer than this (m) are one point: a member this short has zero
/// length, and two members (or a member and a pole) whose ends pair up within it coincide.
pub const COINCIDENT_M: f64 = 1e-6;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawNode {
    id: Spanned<String>,
    p: Spanned<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMember {
    id: Spanned<String>,
    from: Spanned<String>,
    to: Spanned<String>,
    shape: Spanned<String>,
    size: Spanned<f64>,
    roll_deg: Option<Spanned<f64>>,
}

/// The nodes by id; ids unique among nodes, coordinates finite.
fn nodes<'a>(
    src: &Source,
    raw: &'a [Spanned<RawNode>],
) -> Result<HashMap<&'a str, Point3<f64>>, WorldError> {
    let mut seen = HashMap::new();
    let mut out = HashMap::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("node", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, &mut seen)?;
        let p = finite3(src, &r.p, "p", &item)?;
        out.insert(r.id.get_ref().as_str(), Point3::from(p));
    }
    Ok(out)
}

/// The members as poles, after the `[[poles]]` (`poles`); `seen` holds the pole ids, which
/// member ids must not repeat.
pub(super) fn members(
    src: &Source,
    raw_nodes: &[Spanned<RawNode>],
    raw: &[Spanned<RawMember>],
    poles: &[Pole],
    seen: &mut HashMap<String, usize>,
) -> Result<Vec<Pole>, WorldError> {
    let nodes = nodes(src, raw_nodes)?;
    let mut segments = Segments::default();
    for p in poles {
        segments.insert(p.p0, p.end(), format!("pole {:?}", p.id));
    }
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let r = spanned.get_ref();
        let item = item_name("member", i, Some(r.id.get_ref()));
        check_id(src, &r.id, &item, seen)?;
        let pole = member(src, r, &nodes, &item, src.line(spanned.span().start))?;
        if let Some(other) = segments.find(&pole.p0, &pole.end()) {
            return Err(src.error(
                r.id.span(),
                &item,
                format!(
                    "coincides with {other}: the same segment, in either direction, within {COINCIDENT_M:e} m"
                ),
            ));
        }
        segments.insert(pole.p0, pole.end(), item);
        out.push(pole);
    }
    Ok(out)
}

/// One member as the pole from its `from` node to its `to` node (`line`: the member's).
fn member(
    src: &Source,
    r: &RawMember,
    nodes: &HashMap<&str, Point3<f64>>,
    item: &str,
    line: usize,
) -> Result<Pole, WorldError> {
    let (shape, roll) = section(src, &r.shape, &r.roll_deg, item)?;
    let size = positive(src, &r.size, "size", item)?;
    let end = |id: &Spanned<String>| {
        nodes.get(id.get_ref().as_str()).copied().ok_or_else(|| {
            src.error(
                id.span(),
                item,
                format!("node {:?} does not exist", id.get_ref()),
            )
        })
    };
    let (a, b) = (end(&r.from)?, end(&r.to)?);
    let reach = a.coords.amax().max(b.coords.amax());
    if reach.max(size) > MAX_EXTENT_M {
        let span = if size > MAX_EXTENT_M {
            r.size.span()
        } else if a.coords.amax() > MAX_EXTENT_M {
            r.from.span()
        } else {
            r.to.span()
        };
        return Err(src.error(span, item, too_far("member", reach, size)));
    }
    let d = b - a;
    let length = d.norm();
    if length <= COINCIDENT_M {
        return Err(src.error(
            r.to.span(),
            item,
            format!(
                "nodes {:?} and {:?} are {length:?} m apart: a member joins two distinct points (more than {COINCIDENT_M:e} m apart)",
                r.from.get_ref(),
                r.to.get_ref()
            ),
        ));
    }
    Ok(Pole {
        id: r.id.get_ref().clone(),
        shape,
        p0: a,
        dir: Unit::new_normalize(d / d.amax()),
        length,
        size,
        roll,
        line,
    })
}

/// Segments by the grid cells of their ends, to find a coinciding one without comparing
/// every pair (a truss of 100 000 members).
#[derive(Default)]
struct Segments {
    ends: Vec<(Point3<f64>, Point3<f64>, String)>,
    cells: HashMap<[i64; 3], Vec<usize>>,
}

/// The grid's cell edge (m): at least 2·[`COINCIDENT_M`], so two ends within the tolerance
/// are in the same or neighbouring cells.
const CELL_M: f64 = 1e-3;

fn cell(p: &Point3<f64>) -> [i64; 3] {
    // Coordinates are within MAX_EXTENT_M, so the cast neither saturates nor wraps.
    p.coords.map(|x| (x / CELL_M).floor() as i64).into()
}

impl Segments {
    fn insert(&mut self, a: Point3<f64>, b: Point3<f64>, name: String) {
        let k = self.ends.len();
        self.ends.push((a, b, name));
        let (ca, cb) = (cell(&a), cell(&b));
        self.cells.entry(ca).or_default().push(k);
        if cb != ca {
            self.cells.entry(cb).or_default().push(k);
        }
    }

    /// The name of a stored segment with the ends `a`, `b` (either way round) within
    /// [`COINCIDENT_M`].
    fn find(&self, a: &Point3<f64>, b: &Point3<f64>) -> Option<&str> {
        let near = |p: &Point3<f64>, q: &Point3<f64>| (p - q).norm() <= COINCIDENT_M;
        let c = cell(a);
        let neighbours =
            (-1..=1).flat_map(|i| (-1..=1).flat_map(move |j| (-1..=1).map(move |k| [i, j, k])));
        neighbours
            .filter_map(|o| self.cells.get(&[c[0] + o[0], c[1] + o[1], c[2] + o[2]]))
            .flatten()
            .map(|&k| &self.ends[k])
            .find(|(p, q, _)| (near(p, a) && near(q, b)) || (near(p, b) && near(q, a)))
            .map(|(_, _, name)| name.as_str())
    }
}
