//! The planner-data export (OMPL's PlannerData): the tree as plain serialisable data, to JSON,
//! GraphML and DOT, and back from JSON, so users can see and keep what the search explored.

use crate::error::Error;
use crate::sampler::{Expansions, Selection};
use crate::tree::{NodeId, Tree};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One node of an exported tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeData {
    /// Its id (its index in `TreeData::nodes`).
    pub id: u32,
    /// Its parent's id; `None` for the root.
    pub parent: Option<u32>,
    /// Edges from the root.
    pub depth: u32,
    /// Novelty at export time.
    pub novelty: f32,
    /// Selection probability at export time (0 when pruned).
    pub probability: f64,
    /// The batch step that inserted it.
    pub batch: u32,
    /// Expansion seed of its incoming edge (a string above 2^53: [`crate::json_u64`]).
    #[serde(with = "crate::json_u64")]
    pub seed: u64,
    /// Whether it can still be sampled.
    pub live: bool,
    /// How often it was expanded, and how many expansions were feasible (absent in trees
    /// written before curio counted them: zero).
    #[serde(default)]
    pub expansions: Expansions,
    /// Observation row.
    pub obs: Vec<f32>,
    /// Raw action of the incoming edge.
    pub action: Vec<f32>,
    /// The decoded macro-action of the incoming edge (JSON), where the simulator could decode it.
    pub macro_action: Option<String>,
}

/// A whole exported tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeData {
    /// Observation length.
    pub obs_dim: usize,
    /// Raw action length.
    pub action_dim: usize,
    /// Node selection rule.
    pub selection: Selection,
    /// Nodes in id order.
    pub nodes: Vec<NodeData>,
}

impl TreeData {
    /// Exports `tree`, labelling each edge with `macro_action(id)`.
    pub fn from_tree<St>(tree: &Tree<St>, mut macro_action: impl FnMut(NodeId) -> Option<String>) -> Self {
        // Every id comes from `tree.ids()`, so the checked accessors' defaults are never taken.
        let nodes = tree
            .ids()
            .map(|id| NodeData {
                id: id.0,
                parent: tree.parent(id).map(|p| p.0),
                depth: tree.depth(id).unwrap_or_default(),
                novelty: tree.novelty(id).unwrap_or_default(),
                probability: tree.probability(id),
                batch: tree.batch(id).unwrap_or_default(),
                seed: tree.seed(id).unwrap_or_default(),
                live: tree.is_live(id),
                expansions: tree.expansions(id).unwrap_or_default(),
                obs: tree.obs_at(id).to_vec(),
                action: tree.action_at(id).to_vec(),
                macro_action: macro_action(id),
            })
            .collect();
        Self { obs_dim: tree.obs_dim(), action_dim: tree.action_dim(), selection: tree.selection(), nodes }
    }

    /// A search tree's data, each edge's macro-action decoded by `sim` from the state it
    /// left (decoding depends on it) and written as the simulator serialises it.
    pub(crate) fn of_search<S: crate::Simulator>(tree: &Tree<S::State>, sim: &S) -> Self {
        Self::from_tree(tree, |id| {
            let parent = tree.state(tree.parent(id)?)?;
            sim.decode(parent, tree.action_at(id)).and_then(|m| serde_json::to_string(&m).ok())
        })
    }

    /// Rebuilds a tree (without state payloads) that exports to this data again.
    pub fn to_tree(&self) -> Result<Tree<()>, Error> {
        self.validate()?;
        let root = &self.nodes[0];
        let mut t = Tree::new((), &root.obs, self.action_dim, self.selection, self.nodes.len())?;
        for n in &self.nodes[1..] {
            let p = n.parent.expect("validated");
            t.push(NodeId(p), (), &n.obs, &n.action, n.seed, n.novelty, n.batch)?;
        }
        for n in &self.nodes {
            t.set_expansions(NodeId(n.id), n.expansions)?;
        }
        t.set_all_novelty(self.nodes.iter().map(|n| n.novelty));
        for n in &self.nodes {
            if !n.live {
                t.prune(NodeId(n.id))?;
            }
        }
        Ok(t)
    }

    /// Checks the invariants a tree must satisfy: dense ids, one root first, parents before
    /// children, consistent depths and row lengths, finite values.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |detail: String| Err(Error::Malformed { what: "tree", detail });
        if self.nodes.is_empty() {
            return bad("no nodes".into());
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if n.id as usize != i {
                return bad(format!("node at position {i} has id {}", n.id));
            }
            match n.parent {
                None if i != 0 => return bad(format!("node {i} has no parent but is not the root")),
                Some(_) if i == 0 => return bad("the root has a parent".into()),
                Some(p) if p as usize >= i => return bad(format!("node {i}'s parent {p} does not precede it")),
                Some(p) if self.nodes[p as usize].depth + 1 != n.depth => {
                    return bad(format!("node {i} has depth {} under a parent of depth {}", n.depth, self.nodes[p as usize].depth));
                }
                None if n.depth != 0 => return bad("the root's depth is not 0".into()),
                _ => {}
            }
            if n.obs.len() != self.obs_dim || n.action.len() != self.action_dim {
                return bad(format!(
                    "node {i} has {} observation and {} action values; expected {} and {}",
                    n.obs.len(),
                    n.action.len(),
                    self.obs_dim,
                    self.action_dim
                ));
            }
            if !n.novelty.is_finite() || n.obs.iter().chain(&n.action).any(|v| !v.is_finite()) {
                return bad(format!("node {i} holds a non-finite value"));
            }
            if i == 0 && !n.live {
                return bad("the root is pruned".into());
            }
            if n.expansions.feasible > n.expansions.tried {
                return bad(format!("node {i} has {} feasible of {} expansions", n.expansions.feasible, n.expansions.tried));
            }
        }
        Ok(())
    }

    /// Compact JSON (`f32` values written so they parse back bit for bit).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("tree data is always serialisable")
    }

    /// Parses and validates JSON written by [`TreeData::to_json`].
    pub fn from_json(s: &str) -> Result<Self, Error> {
        let d: TreeData = serde_json::from_str(s).map_err(|e| Error::Malformed { what: "tree JSON", detail: e.to_string() })?;
        d.validate()?;
        Ok(d)
    }

    /// GraphML with node attributes novelty, probability, depth, batch, live and edge attribute
    /// macro_action — readable by networkx, Gephi and yEd.
    pub fn to_graphml(&self) -> String {
        let mut s = String::with_capacity(256 + self.nodes.len() * 200);
        s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        s.push_str("<graphml xmlns=\"http://graphml.graphdrawing.org/xmlns\">\n");
        for (id, ty) in [("novelty", "double"), ("probability", "double"), ("depth", "int"), ("batch", "int"), ("live", "boolean")] {
            let _ = writeln!(s, "  <key id=\"{id}\" for=\"node\" attr.name=\"{id}\" attr.type=\"{ty}\"/>");
        }
        s.push_str("  <key id=\"obs\" for=\"node\" attr.name=\"obs\" attr.type=\"string\"/>\n");
        s.push_str("  <key id=\"macro_action\" for=\"edge\" attr.name=\"macro_action\" attr.type=\"string\"/>\n");
        s.push_str("  <graph id=\"tree\" edgedefault=\"directed\">\n");
        for n in &self.nodes {
            let obs: Vec<String> = n.obs.iter().map(|v| v.to_string()).collect();
            let _ = writeln!(
                s,
                "    <node id=\"n{}\"><data key=\"novelty\">{}</data><data key=\"probability\">{}</data><data key=\"depth\">{}</data><data key=\"batch\">{}</data><data key=\"live\">{}</data><data key=\"obs\">{}</data></node>",
                n.id,
                n.novelty,
                n.probability,
                n.depth,
                n.batch,
                n.live,
                obs.join(" ")
            );
        }
        for n in &self.nodes {
            if let Some(p) = n.parent {
                let label = xml_escape(n.macro_action.as_deref().unwrap_or(""));
                let _ = writeln!(s, "    <edge source=\"n{p}\" target=\"n{}\"><data key=\"macro_action\">{label}</data></edge>", n.id);
            }
        }
        s.push_str("  </graph>\n</graphml>\n");
        s
    }

    /// Graphviz DOT, nodes labelled with id and novelty, edges with the macro-action.
    pub fn to_dot(&self) -> String {
        let mut s = String::from("digraph tree {\n  node [shape=circle];\n");
        for n in &self.nodes {
            let _ = writeln!(s, "  n{} [label=\"{}\\n{:.3e}\"{}];", n.id, n.id, n.novelty, if n.live { "" } else { ", style=dashed" });
        }
        for n in &self.nodes {
            if let Some(p) = n.parent {
                let label = n.macro_action.as_deref().unwrap_or("").replace('\\', "\\\\").replace('"', "\\\"");
                let _ = writeln!(s, "  n{p} -> n{} [label=\"{label}\"];", n.id);
            }
        }
        s.push_str("}\n");
        s
    }
}

fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c => o.push(c),
        }
    }
    o
}
