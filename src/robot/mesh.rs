//! URDF collision meshes: finding the file a `<mesh filename>` names (`package://`, `file://`
//! or a path relative to the URDF file), reading it (STL, binary or ASCII; Wavefront OBJ),
//! and its convex hull — the solid the physics collides and the planner's capsules contain.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as PVec;

use super::capsule::MAX_URDF_LENGTH_M;

/// A collision mesh in its `<collision>` element's frame, scaled by the URDF's `scale`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// The file name as the URDF gives it (for messages).
    pub filename: String,
    /// Every vertex of the file, scaled (m).
    pub vertices: Vec<Point3<f64>>,
    /// The vertices of the convex hull of `vertices`.
    pub hull: Vec<Point3<f64>>,
    /// The hull's triangles (indices into `hull`, counter-clockwise seen from outside).
    pub hull_triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The volume of the convex hull (m³): Σ over its triangles of the signed tetrahedra
    /// a · (b × c) / 6 (divergence theorem; any origin).
    pub fn hull_volume(&self) -> f64 {
        self.hull_triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.hull[i as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum::<f64>()
            .abs()
    }
}

/// Where `package://` names are looked up: the folders given (`--package-path`, then
/// `ROS_PACKAGE_PATH`), then the package that holds the URDF file.
#[derive(Clone, Debug, Default)]
pub struct MeshPaths {
    /// The URDF file's folder: relative mesh paths start there.
    pub urdf_dir: Option<PathBuf>,
    /// Folders searched for packages, in order.
    pub package_paths: Vec<PathBuf>,
}

/// How deep below a package path a package's folder may lie (ROS workspaces nest
/// `src/<group>/<package>`).
const PACKAGE_SEARCH_DEPTH: usize = 3;

impl MeshPaths {
    /// The file a URDF mesh `filename` names, or why it cannot be found.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, String> {
        let file = if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inside) = rest
                .split_once('/')
                .ok_or_else(|| "a package:// path needs package/path".to_string())?;
            self.package_dir(package)
                .ok_or_else(|| {
                    format!(
                        "package \"{package}\" not found (searched --package-path, ROS_PACKAGE_PATH and the package holding the URDF)"
                    )
                })?
                .join(inside)
        } else if let Some(path) = filename.strip_prefix("file://") {
            PathBuf::from(path)
        } else if Path::new(filename).is_absolute() {
            PathBuf::from(filename)
        } else {
            match &self.urdf_dir {
                Some(dir) => dir.join(filename),
                None => return Err("a relative mesh path needs the URDF file's folder".into()),
            }
        };
        if file.is_file() {
            Ok(file)
        } else {
            Err(format!("{} does not exist", file.display()))
        }
    }

    /// The folder of package `name`: a folder whose `package.xml` names it, or which is
    /// called so, at most [`PACKAGE_SEARCH_DEPTH`] levels below a package path; last, the
    /// package (a folder with a `package.xml`) that holds the URDF file.
    fn package_dir(&self, name: &str) -> Option<PathBuf> {
        let own = self.urdf_dir.as_ref().and_then(|dir| {
            dir.ancestors()
                .find(|d| d.join("package.xml").is_file())
                .map(Path::to_path_buf)
        });
        let roots = self.package_paths.iter().map(|p| (p, PACKAGE_SEARCH_DEPTH));
        roots
            .chain(own.iter().map(|p| (p, 0)))
            .find_map(|(root, depth)| find_package(root, name, depth))
    }
}

/// The package `name` at or below `dir`, breadth first, at most `depth` levels down.
fn find_package(dir: &Path, name: &str, depth: usize) -> Option<PathBuf> {
    let mut level = vec![dir.to_path_buf()];
    for _ in 0..=depth {
        if let Some(found) = level.iter().find(|d| is_package(d, name)) {
            return Some(found.clone());
        }
        let mut next: Vec<PathBuf> = level
            .iter()
            .filter_map(|d| std::fs::read_dir(d).ok())
            .flat_map(|entries| entries.flatten().map(|e| e.path()))
            .filter(|p| {
                p.is_dir()
                    && !p
                        .file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            })
            .collect();
        next.sort();
        level = next;
    }
    None
}

/// Whether `dir` is package `name`: its `package.xml` says `<name>name</name>`, or it has
/// none and is called `name`.
fn is_package(dir: &Path, name: &str) -> bool {
    match std::fs::read_to_string(dir.join("package.xml")) {
        Ok(xml) => xml
            .split_once("<name>")
            .and_then(|(_, rest)| rest.split_once("</name>"))
            .is_some_and(|(n, _)| n.trim() == name),
        Err(_) => dir.file_name().is_some_and(|n| n == name),
    }
}

/// Reads the mesh a URDF `<mesh filename scale>` names, scaled, with its convex hull.
/// Refused: an unknown extension, an unreadable file, vertices that are not finite or lie
/// over [`MAX_URDF_LENGTH_M`] away, and a flat mesh (no volume to collide with).
pub fn load(filename: &str, scale: [f64; 3], paths: &MeshPaths) -> Result<Mesh, String> {
    if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
        return Err(format!("scale {scale:?} must be finite and non-zero"));
    }
    let file = paths.resolve(filename)?;
    let extension = file
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let raw = match extension.as_str() {
        "stl" => read_stl(&file),
        "obj" => read_obj(&file),
        _ => Err("only STL and OBJ meshes are read".into()),
    }
    .map_err(|e| format!("{}: {e}", file.display()))?;
    let vertices: Vec<Point3<f64>> = raw
        .iter()
        .map(|v| Point3::from(Vector3::from(*v).component_mul(&Vector3::from(scale))))
        .collect();
    let bad = vertices
        .iter()
        .find(|v| !v.coords.iter().all(|x| x.is_finite()) || v.coords.norm() > MAX_URDF_LENGTH_M);
    if let Some(v) = bad {
        return Err(format!(
            "vertex {v} is not finite or is over {MAX_URDF_LENGTH_M} m away"
        ));
    }
    let (hull, hull_triangles) = convex_hull(&vertices).ok_or_else(|| {
        format!(
            "{} vertices span no volume (a collision mesh must be solid)",
            vertices.len()
        )
    })?;
    Ok(Mesh {
        filename: filename.to_string(),
        vertices,
        hull,
        hull_triangles,
    })
}

fn read_stl(file: &Path) -> Result<Vec<[f64; 3]>, String> {
    let mut reader = std::fs::File::open(file).map_err(|e| e.to_string())?;
    let mesh = stl_io::read_stl(&mut reader).map_err(|e| format!("not a valid STL file: {e}"))?;
    Ok(mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect())
}

fn read_obj(file: &Path) -> Result<Vec<[f64; 3]>, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        ..tobj::LoadOptions::default()
    };
    let (models, _) =
        tobj::load_obj(file, &options).map_err(|e| format!("not a valid OBJ file: {e}"))?;
    Ok(models
        .iter()
        .flat_map(|m| m.mesh.positions.chunks_exact(3))
        .map(|p| [p[0], p[1], p[2]].map(f64::from))
        .collect())
}

/// A convex hull: its vertices and its triangles (indices into them).
type Hull = (Vec<Point3<f64>>, Vec<[u32; 3]>);

/// The convex hull (vertices, triangles) of `points`; `None` when they span no volume.
fn convex_hull(points: &[Point3<f64>]) -> Option<Hull> {
    let input: Vec<PVec> = points.iter().map(|p| PVec::new(p.x, p.y, p.z)).collect();
    let (hull, triangles) = parry3d_f64::transformation::try_convex_hull(&input).ok()?;
    let hull: Vec<Point3<f64>> = hull.iter().map(|v| Point3::new(v.x, v.y, v.z)).collect();
    let mesh = Mesh {
        filename: String::new(),
        vertices: Vec::new(),
        hull,
        hull_triangles: triangles,
    };
    let (lo, hi) = points.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
    );
    let diagonal = (hi - lo).norm();
    // A flat hull has no volume; relative to the mesh's size, so units do not matter.
    (mesh.hull_volume() > 1e-9 * diagonal.powi(3)).then_some((mesh.hull, mesh.hull_triangles))
}

/// How much the planner's capsules exceed a robot's collision meshes: over every mesh, the
/// capsules fitted to it against its convex hull (the solid the physics collides).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFit {
    pub meshes: usize,
    pub capsules: usize,
    /// Σ of the meshes' hull volumes (m³).
    pub hull_volume: f64,
    /// Σ of their capsules' volumes (m³; overlaps counted twice, so an upper bound).
    pub capsule_volume: f64,
    /// The mesh whose capsules exceed its hull most: link, file and volume ratio.
    pub worst: (String, String, f64),
}

impl MeshFit {
    /// The capsules' volume over the hulls'.
    pub fn ratio(&self) -> f64 {
        self.capsule_volume / self.hull_volume
    }
}

/// [`MeshFit`] of the links' meshes; `None` for a robot without any.
pub fn fit(links: &[super::LinkInfo]) -> Option<MeshFit> {
    let mut out: Option<MeshFit> = None;
    for link in links {
        for (shape, _) in &link.shapes {
            let super::capsule::Shape::Mesh(mesh) = shape else {
                continue;
            };
            let capsules = super::capsule::mesh_capsules(mesh);
            let volume: f64 = capsules.iter().map(super::capsule::Capsule::volume).sum();
            let hull = mesh.hull_volume();
            let fit = out.get_or_insert_with(|| MeshFit {
                meshes: 0,
                capsules: 0,
                hull_volume: 0.0,
                capsule_volume: 0.0,
                worst: (String::new(), String::new(), 0.0),
            });
            fit.meshes += 1;
            fit.capsules += capsules.len();
            fit.hull_volume += hull;
            fit.capsule_volume += volume;
            if volume / hull > fit.worst.2 {
                fit.worst = (link.name.clone(), mesh.filename.clone(), volume / hull);
            }
        }
    }
    out
}
