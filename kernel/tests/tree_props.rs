//! Property tests of the search tree and its novelty-weighted sampler.

use curio::rng::stream;
use curio::{NodeId, Selection, Tree, TreeData};
use proptest::prelude::*;

/// Builds a tree from (parent choice, novelty) pairs: each new node's parent is an existing node.
fn build(ops: &[(u32, f32)], selection: Selection) -> Tree<u32> {
    // Room for half the nodes: the rest arrive after an explicit `reserve`.
    let mut t = Tree::new(0u32, &[0.0, 0.0], 1, selection, ops.len() / 2 + 1).unwrap();
    for (k, &(p, nov)) in ops.iter().enumerate() {
        let parent = NodeId(p % t.len() as u32);
        let obs = [k as f32, nov];
        if t.is_full() {
            t.reserve(ops.len() + 1 - t.len());
        }
        t.push(parent, k as u32 + 1, &obs, &[nov * 0.5], k as u64 * 7919, nov, (k / 10) as u32).unwrap();
        // Some parents' expansions fail, so selection by feasibility has counts to weigh.
        t.record_expansion(parent, k % 3 != 0).unwrap();
    }
    t.refresh_selection();
    t
}

fn selection() -> impl Strategy<Value = Selection> {
    (prop_oneof![Just(0.1f64), Just(1.0), Just(7.5), Just(1e4)], any::<bool>(), any::<bool>())
        .prop_map(|(temperature, standardize, by_feasibility)| Selection { temperature, standardize, by_feasibility })
}

proptest! {
    #[test]
    fn parents_precede_children_and_reach_the_root(ops in prop::collection::vec((any::<u32>(), -1e3f32..1e3), 0..200)) {
        let t = build(&ops, Selection::PAPER);
        for id in t.ids() {
            if let Some(p) = t.parent(id) {
                prop_assert!(p < id);
                prop_assert_eq!(t.depth(p).unwrap() + 1, t.depth(id).unwrap());
            } else {
                prop_assert_eq!(id, NodeId::ROOT);
            }
            let path = t.path(id).unwrap();
            prop_assert_eq!(path[0], NodeId::ROOT);
            prop_assert_eq!(*path.last().unwrap(), id);
            prop_assert_eq!(path.len() as u32, t.depth(id).unwrap() + 1);
            for w in path.windows(2) {
                prop_assert_eq!(t.parent(w[1]), Some(w[0]));
            }
        }
    }

    #[test]
    fn probabilities_sum_to_one(ops in prop::collection::vec((any::<u32>(), -1e30f32..1e30), 0..300), sel in selection(), rescore in any::<bool>()) {
        let mut t = build(&ops, sel);
        if rescore {
            let n = t.len();
            t.set_all_novelty((0..n).map(|i| (i as f32 * 0.37).sin() * 1e3));
        }
        let sum: f64 = t.ids().map(|id| t.probability(id)).sum();
        prop_assert!((sum - 1.0).abs() < 1e-9, "sum {}", sum);
        for id in t.ids() {
            let p = t.probability(id);
            prop_assert!(p.is_finite() && p >= 0.0);
        }
    }

    #[test]
    fn pruned_nodes_are_never_sampled(ops in prop::collection::vec((any::<u32>(), -5f32..5.0), 1..100), prune in prop::collection::vec(any::<u32>(), 0..50), seed in any::<u64>()) {
        let mut t = build(&ops, Selection::PAPER);
        for p in prune {
            let id = NodeId(1 + p % (t.len() as u32 - 1).max(1));
            if id.index() < t.len() {
                t.prune(id).unwrap();
            }
        }
        let mut rng = stream(seed, 0);
        for _ in 0..500 {
            let id = t.sample(&mut rng);
            prop_assert!(t.is_live(id));
            prop_assert!(t.probability(id) > 0.0);
        }
        prop_assert!(t.prune(NodeId::ROOT).is_err());
    }

    #[test]
    fn json_export_round_trips(ops in prop::collection::vec((any::<u32>(), -1e6f32..1e6), 0..100), prune in prop::collection::vec(any::<u32>(), 0..10)) {
        let mut t = build(&ops, Selection::REFERENCE);
        // Export after a refresh: the probabilities are then exactly the softmax of the novelty
        // column, which is what a rebuilt tree recomputes.
        t.refresh_selection();
        for p in prune {
            if t.len() > 1 {
                t.prune(NodeId(1 + p % (t.len() as u32 - 1))).unwrap();
            }
        }
        let data = TreeData::from_tree(&t, |id| Some(format!("{{\"edge\":{}}}", id.0)));
        let back = TreeData::from_json(&data.to_json()).unwrap();
        prop_assert_eq!(&back, &data);
        let rebuilt = back.to_tree().unwrap();
        let again = TreeData::from_tree(&rebuilt, |id| Some(format!("{{\"edge\":{}}}", id.0)));
        prop_assert_eq!(again, data);
    }
}

/// Sampling frequencies match the softmax weights (times the feasible fraction where selection
/// is by feasibility): a chi-square test with a fixed seed.
#[test]
fn sampler_frequencies_match_softmax_weights() {
    for sel in [Selection { temperature: 0.7, standardize: false, by_feasibility: false }, Selection::PAPER] {
        let nov: Vec<f32> = (0..40).map(|i| ((i * 7919) % 13) as f32 * 0.3 - 1.0).collect();
        let ops: Vec<(u32, f32)> = nov.iter().enumerate().map(|(i, &v)| (i as u32, v)).collect();
        let mut t = build(&ops, sel);
        t.refresh_selection();
        // Expected softmax probabilities computed independently of the sum-tree.
        let all: Vec<f64> = t.ids().map(|id| t.novelty(id).unwrap() as f64).collect();
        let (mean, std) = {
            let m = all.iter().sum::<f64>() / all.len() as f64;
            (m, (all.iter().map(|v| (v - m).powi(2)).sum::<f64>() / all.len() as f64).sqrt())
        };
        let z: Vec<f64> = all.iter().map(|v| if sel.standardize { (v - mean) / std } else { *v }).collect();
        let zmax = z.iter().cloned().fold(f64::MIN, f64::max);
        let fraction = |id| {
            let e = t.expansions(id).unwrap();
            if sel.by_feasibility { (e.feasible as f64 + 1.0) / (e.tried as f64 + 1.0) } else { 1.0 }
        };
        assert!(t.ids().any(|id| fraction(id) < 1.0) == sel.by_feasibility);
        let w: Vec<f64> = z.iter().zip(t.ids()).map(|(v, id)| ((v - zmax) / sel.temperature).exp() * fraction(id)).collect();
        let total: f64 = w.iter().sum();
        for (id, wi) in t.ids().zip(&w) {
            assert!((t.probability(id) - wi / total).abs() < 1e-6, "node {id:?}: {} vs {}", t.probability(id), wi / total);
        }
        let draws = 200_000;
        let mut counts = vec![0u64; t.len()];
        let mut rng = stream(42, 0);
        for _ in 0..draws {
            counts[t.sample(&mut rng).index()] += 1;
        }
        let chi2: f64 = counts
            .iter()
            .zip(&w)
            .map(|(&c, wi)| {
                let e = draws as f64 * wi / total;
                (c as f64 - e).powi(2) / e
            })
            .sum();
        // 40 degrees of freedom: the 99.9th percentile of chi-square(40) is 73.4.
        assert!(chi2 < 73.4, "chi-square {chi2} for {sel:?}");
    }
}

/// `prune_low_probability` removes only the least likely nodes and never more mass than asked.
#[test]
fn low_probability_pruning_keeps_the_likely_nodes() {
    let ops: Vec<(u32, f32)> = (0..100).map(|i| (0, i as f32 / 10.0)).collect();
    let mut t = build(&ops, Selection { temperature: 1.0, standardize: false, by_feasibility: false });
    let before: Vec<f64> = t.ids().map(|id| t.probability(id)).collect();
    let mut scratch = Vec::new();
    let pruned = t.prune_low_probability(0.05, &mut scratch);
    assert!(pruned > 0);
    let removed: f64 = t.ids().filter(|&id| !t.is_live(id)).map(|id| before[id.index()]).sum();
    assert!(removed <= 0.05 + 1e-12);
    let max_pruned = t.ids().filter(|&id| !t.is_live(id)).filter_map(|id| t.novelty(id)).fold(f32::MIN, f32::max);
    let min_live = t.ids().filter(|&id| t.is_live(id) && id != NodeId::ROOT).filter_map(|id| t.novelty(id)).fold(f32::MAX, f32::min);
    assert!(max_pruned <= min_live);
}

#[test]
fn malformed_tree_data_is_rejected() {
    let t = build(&[(0, 1.0), (1, 2.0)], Selection::PAPER);
    let good = TreeData::from_tree(&t, |_| None);
    assert!(good.validate().is_ok());
    // Each malformation is refused for what it is, by validate() and by from_json() of
    // well-formed JSON holding it (not by a JSON syntax error).
    let tree_error = |d: &TreeData| match d.validate() {
        Err(curio::Error::Malformed { what: "tree", detail }) => {
            let parsed = TreeData::from_json(&d.to_json());
            assert!(matches!(&parsed, Err(curio::Error::Malformed { what: "tree", .. })), "from_json: {parsed:?}");
            detail
        }
        other => panic!("expected a malformed tree, got {other:?}"),
    };
    let mut bad = good.clone();
    bad.nodes[2].parent = Some(2);
    assert!(tree_error(&bad).contains("does not precede"));
    let mut bad = good.clone();
    bad.nodes[1].obs.pop();
    assert!(tree_error(&bad).contains("observation"));
    assert!(bad.to_tree().is_err());
    let mut bad = good.clone();
    bad.nodes[1].depth = 5;
    assert!(tree_error(&bad).contains("depth"));
    let mut bad = good.clone();
    bad.nodes[1].id = 7;
    assert!(tree_error(&bad).contains("has id"));
    let mut bad = good.clone();
    bad.nodes[2].parent = None;
    assert!(tree_error(&bad).contains("no parent"));
    let mut bad = good.clone();
    bad.nodes[0].expansions = curio::Expansions { tried: 1, feasible: 2 };
    assert!(tree_error(&bad).contains("feasible of"));
    let mut bad = good.clone();
    bad.nodes.clear();
    assert!(tree_error(&bad).contains("no nodes"));
    assert!(matches!(TreeData::from_json("{not json"), Err(curio::Error::Malformed { what: "tree JSON", .. })));
}

#[test]
fn a_full_tree_refuses_a_push_until_reserved() {
    // The tree used to regrow silently past its reservation, allocating on the search path.
    let mut t = Tree::new(0u32, &[0.0], 1, Selection::PAPER, 3).unwrap();
    t.push(NodeId::ROOT, 1, &[1.0], &[0.1], 1, 0.5, 1).unwrap();
    t.push(NodeId::ROOT, 2, &[2.0], &[0.2], 2, 0.7, 1).unwrap();
    assert!(t.is_full());
    assert_eq!(t.push(NodeId::ROOT, 3, &[3.0], &[0.3], 3, 0.9, 1), Err(curio::Error::TreeFull { capacity: 3 }));
    assert_eq!(t.len(), 3, "a refused push leaves the tree as it was");
    t.reserve(2);
    assert_eq!(t.capacity(), 5);
    let id = t.push(NodeId::ROOT, 3, &[3.0], &[0.3], 3, 0.9, 1).unwrap();
    assert_eq!(t.state(id), Some(&3));
    let sum: f64 = t.ids().map(|id| t.probability(id)).sum();
    assert!((sum - 1.0).abs() < 1e-12);
}
