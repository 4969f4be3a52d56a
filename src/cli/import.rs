//! `trussclimb import`: the node and member tables a structural model exports (CSV) → a
//! world TOML in nodes/members form. The world and its robot are loaded before it is
//! written, and a problem of the world is reported at the CSV row it came from.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};

use super::{load_robot, write_atomic};
use trussclimb::world::{World, WorldError};

const EXAMPLE: &str = "\
Example:
  trussclimb import --nodes nodes.csv --members members.csv --units mm --out tower.toml
  trussclimb check tower.toml

  nodes.csv                 members.csv
  id,x,y,z                  id,from,to,shape,size,roll_deg
  N1,0,0,0                  M1,N1,N2,cylinder,60,
  N2,0,0,3000               M2,N2,N3,square,60,15
  N3,0,500,3000

Columns are found by their header name, in any order (case does not matter); other columns
are ignored. shape is \"cylinder\" (size: the diameter) or \"square\" (size: the side,
roll_deg: the turn of its section about the from→to axis). --units mm divides x, y, z and
size by 1000. The world holds the robot, the nodes and the members only: add [[footholds]]
on the members (a member id is a pole id) and [[steps]] to plan on it
(docs/world-format.md).";

#[derive(Args, Debug)]
#[command(after_help = EXAMPLE)]
pub struct CsvImportArgs {
    /// The nodes table: a header row naming the columns id, x, y, z.
    #[arg(long, value_name = "NODES.csv")]
    pub nodes: PathBuf,
    /// The members table: columns id, from, to (node ids), shape, size and optionally roll_deg.
    #[arg(long, value_name = "MEMBERS.csv")]
    pub members: PathBuf,
    /// The world TOML to write (atomically).
    #[arg(long, value_name = "WORLD.toml")]
    pub out: PathBuf,
    /// The unit of the coordinates and sizes in the tables (the world is in metres).
    #[arg(long, value_enum, default_value_t = Units::M)]
    pub units: Units,
    /// The robot: climbot5d, climbot6d or a URDF file (a path from here; the world names it
    /// relative to its own folder).
    #[arg(long, value_name = "NAME_OR_URDF", default_value = "climbot5d")]
    pub robot: String,
    /// The world's name [default: the output file's name without extension].
    #[arg(long)]
    pub name: Option<String>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum Units {
    M,
    Mm,
}

impl Units {
    /// What a table's number is divided by to give metres (a division, so that 60 mm is
    /// the same f64 as 0.06 m).
    fn per_metre(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Mm => 1000.0,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Mm => "mm",
        }
    }
}

pub fn run(args: &CsvImportArgs) -> Result<ExitCode> {
    let per_metre = args.units.per_metre();
    let nodes = read_nodes(&args.nodes, per_metre)?;
    let members = read_members(&args.members, per_metre)?;
    let name = match &args.name {
        Some(name) => name.clone(),
        None => args
            .out
            .file_stem()
            .context("--out has no file name")?
            .to_string_lossy()
            .into_owned(),
    };
    let robot = robot_entry(&args.robot, &args.out)?;
    let (text, origins) = world_text(&name, &robot, &nodes, &members, args);
    let out_name = args.out.display().to_string();
    let world = World::from_str(&text, &out_name, folder(&args.out))
        .map_err(|e| at_row(&e, &origins, &args.robot))?;
    load_robot(&world).with_context(|| format!("--robot {}", args.robot))?;
    write_atomic(&args.out, text.as_bytes())?;
    println!(
        "{out_name}: {} nodes, {} members; add footholds and steps to plan on it",
        nodes.len(),
        members.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// The folder of `path` ("." for a bare file name).
fn folder(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

struct NodeRow {
    id: String,
    p: [f64; 3],
    line: u64,
}

struct MemberRow {
    id: String,
    from: String,
    to: String,
    shape: String,
    size: f64,
    roll_deg: Option<f64>,
    line: u64,
}

fn read_nodes(path: &Path, per_metre: f64) -> Result<Vec<NodeRow>> {
    let table = Table::read(path, &["id", "x", "y", "z"], &[])?;
    let mut ids = HashMap::new();
    let mut out = Vec::with_capacity(table.rows.len());
    for row in table.rows() {
        let id = row.text("id")?;
        row.unique(&mut ids, "node", id)?;
        let p = [row.number("x")?, row.number("y")?, row.number("z")?].map(|x| x / per_metre);
        out.push(NodeRow {
            id: id.to_string(),
            p,
            line: row.line,
        });
    }
    Ok(out)
}

fn read_members(path: &Path, per_metre: f64) -> Result<Vec<MemberRow>> {
    let required = ["id", "from", "to", "shape", "size"];
    let table = Table::read(path, &required, &["roll_deg"])?;
    let mut ids = HashMap::new();
    let mut out = Vec::with_capacity(table.rows.len());
    for row in table.rows() {
        let id = row.text("id")?;
        row.unique(&mut ids, "member", id)?;
        let shape = row.text("shape")?.to_string();
        // A table has one roll column for every member; a cylinder's 0 there is no roll.
        let roll_deg = row
            .optional_number("roll_deg")?
            .filter(|&r| !(shape == "cylinder" && r == 0.0));
        out.push(MemberRow {
            id: id.to_string(),
            from: row.text("from")?.to_string(),
            to: row.text("to")?.to_string(),
            size: row.number("size")? / per_metre,
            shape,
            roll_deg,
            line: row.line,
        });
    }
    Ok(out)
}

/// A CSV file's rows with its header's column indices.
struct Table {
    file: String,
    columns: HashMap<&'static str, usize>,
    rows: Vec<csv::StringRecord>,
}

impl Table {
    /// Reads `path`, finding the `required` and `optional` columns by header name.
    fn read(path: &Path, required: &[&'static str], optional: &[&'static str]) -> Result<Table> {
        let file = path.display().to_string();
        let mut reader = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| anyhow!("{file}: cannot read: {e}"))?;
        let header = reader.headers().map_err(|e| csv_error(&file, &e))?.clone();
        let mut columns = HashMap::new();
        for &name in required.iter().chain(optional) {
            match header.iter().position(|h| h.eq_ignore_ascii_case(name)) {
                Some(i) => {
                    columns.insert(name, i);
                }
                None if required.contains(&name) => bail!(
                    "{file}:{}: no column {name:?} in the header (it names: {}; needed: {})",
                    header.position().map_or(1, |p| p.line()),
                    header.iter().collect::<Vec<_>>().join(","),
                    required.join(",")
                ),
                None => {}
            }
        }
        let rows = reader
            .records()
            .map(|r| r.map_err(|e| csv_error(&file, &e)))
            .collect::<Result<_>>()?;
        Ok(Table {
            file,
            columns,
            rows,
        })
    }

    fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(|record| Row {
            table: self,
            record,
            line: record.position().map_or(0, |p| p.line()),
        })
    }
}

fn csv_error(file: &str, e: &csv::Error) -> anyhow::Error {
    let what = match e.kind() {
        csv::ErrorKind::Utf8 { err, .. } => format!("not UTF-8 text ({err})"),
        csv::ErrorKind::Io(err) => format!("cannot read: {err}"),
        _ => e.to_string(),
    };
    match e.position() {
        Some(p) => anyhow!("{file}:{}: {what}", p.line()),
        None => anyhow!("{file}: {what}"),
    }
}

/// One data row: its cells by column name, errors naming file, line and column.
struct Row<'a> {
    table: &'a Table,
    record: &'a csv::StringRecord,
    line: u64,
}

impl Row<'_> {
    fn error(&self, column: &str, problem: String) -> anyhow::Error {
        let n = self.table.columns.get(column).map_or(0, |i| i + 1);
        anyhow!(
            "{}:{}: column {column:?} ({n}): {problem}",
            self.table.file,
            self.line
        )
    }

    /// The cell, or None where the row ends before the column or the table has none.
    fn cell(&self, column: &str) -> Option<&str> {
        let i = *self.table.columns.get(column)?;
        self.record.get(i).filter(|s| !s.is_empty())
    }

    fn text(&self, column: &str) -> Result<&str> {
        self.cell(column)
            .ok_or_else(|| self.error(column, "has no value".into()))
    }

    fn number(&self, column: &str) -> Result<f64> {
        let text = self.text(column)?;
        match text.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.error(column, format!("{text:?} is not a finite number"))),
        }
    }

    fn optional_number(&self, column: &str) -> Result<Option<f64>> {
        self.cell(column).map(|_| self.number(column)).transpose()
    }

    /// Refuses an id seen before in this table (`ids`: id → line).
    fn unique(&self, ids: &mut HashMap<String, u64>, kind: &str, id: &str) -> Result<()> {
        match ids.insert(id.to_string(), self.line) {
            Some(first) => Err(self.error(
                "id",
                format!("{kind} {id:?} is defined twice (first on line {first})"),
            )),
            None => Ok(()),
        }
    }
}

/// The robot as the world names it: a URDF path made relative to the world's folder.
fn robot_entry(robot: &str, out: &Path) -> Result<String> {
    if !robot.ends_with(".urdf") {
        return Ok(robot.to_string());
    }
    let urdf = std::fs::canonicalize(robot).with_context(|| format!("--robot {robot}"))?;
    let dir = std::fs::canonicalize(folder(out))
        .with_context(|| format!("the folder of --out {}", out.display()))?;
    let common = urdf
        .components()
        .zip(dir.components())
        .take_while(|(a, b)| a == b)
        .count();
    let mut rel = PathBuf::new();
    for _ in common..dir.components().count() {
        rel.push("..");
    }
    rel.extend(urdf.components().skip(common));
    Ok(rel.to_string_lossy().into_owned())
}

/// Where an item of the generated world came from: its first TOML line, its CSV file and
/// line.
struct Origin {
    toml_line: usize,
    file: String,
    line: u64,
}

/// The world TOML and the origin of each of its items, in line order.
fn world_text(
    name: &str,
    robot: &str,
    nodes: &[NodeRow],
    members: &[MemberRow],
    args: &CsvImportArgs,
) -> (String, Vec<Origin>) {
    let mut out = Text::default();
    let source = |p: &Path| p.display().to_string().replace(['\n', '\r'], " ");
    out.line(&format!(
        "# Imported by `trussclimb import` from {} and {} (--units {}); metres.",
        source(&args.nodes),
        source(&args.members),
        args.units.name()
    ));
    out.line("# Nodes and members only: add [[footholds]] on the members (a member id is a pole");
    out.line("# id) and [[steps]] or [[climbs]] to plan on it (docs/world-format.md).");
    out.line(&format!("name = {}", quoted(name)));
    out.line(&format!("robot = {}", quoted(robot)));
    let mut origins = Vec::with_capacity(nodes.len() + members.len());
    let nodes_file = source(&args.nodes);
    for n in nodes {
        out.line("");
        origins.push(out.origin(&nodes_file, n.line));
        out.line("[[nodes]]");
        out.line(&format!("id = {}", quoted(&n.id)));
        let [x, y, z] = n.p.map(float);
        out.line(&format!("p = [{x}, {y}, {z}]"));
    }
    let members_file = source(&args.members);
    for m in members {
        out.line("");
        origins.push(out.origin(&members_file, m.line));
        out.line("[[members]]");
        out.line(&format!("id = {}", quoted(&m.id)));
        out.line(&format!("from = {}", quoted(&m.from)));
        out.line(&format!("to = {}", quoted(&m.to)));
        out.line(&format!("shape = {}", quoted(&m.shape)));
        out.line(&format!("size = {}", float(m.size)));
        if let Some(roll) = m.roll_deg {
            out.line(&format!("roll_deg = {}", float(roll)));
        }
    }
    (out.text, origins)
}

/// TOML text built line by line, counting its lines.
#[derive(Default)]
struct Text {
    text: String,
    lines: usize,
}

impl Text {
    fn line(&mut self, s: &str) {
        self.text.push_str(s);
        self.text.push('\n');
        self.lines += 1 + s.matches('\n').count();
    }

    /// The origin of the item starting on the next line.
    fn origin(&self, file: &str, line: u64) -> Origin {
        Origin {
            toml_line: self.lines + 1,
            file: file.to_string(),
            line,
        }
    }
}

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn float(x: f64) -> String {
    toml::Value::Float(x).to_string()
}

/// A problem of the generated world, named at the CSV row of its item (or at `--robot`).
fn at_row(e: &WorldError, origins: &[Origin], robot: &str) -> anyhow::Error {
    let i = origins.partition_point(|o| o.toml_line <= e.line);
    match i.checked_sub(1).map(|i| &origins[i]) {
        Some(o) => anyhow!("{}:{}: {}: {}", o.file, o.line, e.item, e.message),
        None => anyhow!("--robot {robot}: {}", e.message),
    }
}
