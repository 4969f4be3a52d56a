//! A route written back as a world: the input world's text, then every grasp the route uses
//! that is not a foothold of the world as a foothold `R1`, `R2`, … and the route as the climb
//! `ROUTE` (ids that the world already uses get a suffix), so that any tool that reads the
//! world format can reproduce and check it (`trussclimb verify ROUTE.toml --climb ROUTE`).

use std::collections::{HashMap, HashSet};

use super::{Route, Search};
use crate::world::World;

/// The route as world text, and the ids it gave.
#[derive(Clone, Debug)]
pub struct RouteWorld {
    pub text: String,
    /// The climb's id.
    pub climb: String,
    /// Per move: the base, from and to foothold ids.
    pub steps: Vec<[String; 3]>,
    /// The footholds added, in order.
    pub added: Vec<String>,
}

/// `base`, or `base-2`, `base-3`, … whichever `taken` does not hold.
fn free_id(base: &str, taken: &HashSet<String>) -> String {
    (1..)
        .map(|k| {
            if k == 1 {
                base.to_string()
            } else {
                format!("{base}-{k}")
            }
        })
        .find(|id| !taken.contains(id))
        .unwrap_or_default()
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The world text of `route` found by `search` on `world`.
pub fn route_world(world: &World, search: &Search, route: &Route) -> RouteWorld {
    let mut taken: HashSet<String> = world.footholds.iter().map(|f| f.id.clone()).collect();
    let mut ids: HashMap<u32, String> = HashMap::new();
    let mut added = Vec::new();
    let mut text = world.text.clone();
    if !text.ends_with('\n') {
        text.push('\n');
    }
    text.push_str("\n# The route found by `trussclimb route` (docs/route.md).\n");
    let mut next = 1;
    let mut name = |g: u32, text: &mut String| -> String {
        if let Some(id) = ids.get(&g) {
            return id.clone();
        }
        let grasp = &search.grasps.list[g as usize];
        let id = match grasp.foothold {
            Some(i) => world.footholds[i].id.clone(),
            None => {
                let id = loop {
                    let id = format!("R{next}");
                    next += 1;
                    if !taken.contains(&id) {
                        break id;
                    }
                };
                taken.insert(id.clone());
                *text += &format!(
                    "\n[[footholds]]\nid = {}\npole = {}\nt = {}\ngamma_deg = {}\nflip = {}\n",
                    toml_str(&id),
                    toml_str(&world.poles[grasp.pole].id),
                    grasp.t,
                    grasp.gamma_deg,
                    grasp.flip
                );
                added.push(id.clone());
                id
            }
        };
        ids.insert(g, id.clone());
        id
    };
    let steps: Vec<[String; 3]> = route
        .moves
        .iter()
        .map(|m| [m.base_grasp, m.from, m.to].map(|g| name(g, &mut text)))
        .collect();
    let climbs: HashSet<String> = world.climbs.iter().map(|c| c.id.clone()).collect();
    let climb = free_id("ROUTE", &climbs);
    let listed: Vec<String> = steps
        .iter()
        .map(|s| {
            format!(
                "  [{}, {}, {}],",
                toml_str(&s[0]),
                toml_str(&s[1]),
                toml_str(&s[2])
            )
        })
        .collect();
    let base = route.moves.first().map_or("g1", |m| m.base.name());
    text += &format!(
        "\n[[climbs]]\nid = {}\nbase_gripper = \"{base}\"\nsteps = [\n{}\n]\n",
        toml_str(&climb),
        listed.join("\n")
    );
    RouteWorld {
        text,
        climb,
        steps,
        added,
    }
}
