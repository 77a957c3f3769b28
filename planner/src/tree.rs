//! The search tree: states, parents, costs-to-come, children and the kd-tree over them.

use crate::kdtree::KdTree;
use crate::space::distance;

/// Parent of the root.
pub const ROOT: u32 = u32::MAX;

/// A tree of states rooted at node 0.
#[derive(Debug, Clone)]
pub struct Tree {
    dim: usize,
    w: Vec<f64>,
    q: Vec<f64>,
    /// Parent per node ([`ROOT`] for node 0).
    pub parent: Vec<u32>,
    /// Cost-to-come per node (weighted path length from the root).
    pub cost: Vec<f64>,
    /// Children per node, in the order they were attached.
    pub children: Vec<Vec<u32>>,
    /// Nearest-neighbour index over the nodes.
    pub kd: KdTree,
}

impl Tree {
    /// A tree holding only `root`.
    pub fn new(root: &[f64], w: &[f64]) -> Tree {
        let mut t = Tree {
            dim: root.len(),
            w: w.to_vec(),
            q: Vec::new(),
            parent: Vec::new(),
            cost: Vec::new(),
            children: Vec::new(),
            kd: KdTree::new(w),
        };
        t.push(root, ROOT, 0.0);
        t
    }

    fn push(&mut self, q: &[f64], parent: u32, cost: f64) -> u32 {
        let id = self.parent.len() as u32;
        self.q.extend_from_slice(q);
        self.parent.push(parent);
        self.cost.push(cost);
        self.children.push(Vec::new());
        self.kd.insert(q);
        if parent != ROOT {
            self.children[parent as usize].push(id);
        }
        id
    }

    /// Number of nodes.
    #[inline]
    pub fn len(&self) -> usize {
        self.parent.len()
    }

    /// Always false (a tree has its root).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    /// The state of node `i`.
    #[inline]
    pub fn q(&self, i: u32) -> &[f64] {
        let s = i as usize * self.dim;
        &self.q[s..s + self.dim]
    }

    /// Attach `q` under `parent`; its cost is the parent's plus the edge length.
    pub fn add(&mut self, q: &[f64], parent: u32) -> u32 {
        let c = self.cost[parent as usize] + distance(&self.w, self.q(parent), q);
        self.push(q, parent, c)
    }

    /// Attach `q` under `parent` with a given cost (used when the edge length is known).
    pub fn add_with_cost(&mut self, q: &[f64], parent: u32, cost: f64) -> u32 {
        self.push(q, parent, cost)
    }

    /// Move `node` under `new_parent` with cost-to-come `new_cost`, and lower the costs of
    /// its whole subtree by the same amount.
    pub fn reparent(&mut self, node: u32, new_parent: u32, new_cost: f64) {
        let old = self.parent[node as usize];
        if old != ROOT {
            let ch = &mut self.children[old as usize];
            if let Some(pos) = ch.iter().position(|&c| c == node) {
                ch.remove(pos);
            }
        }
        self.parent[node as usize] = new_parent;
        self.children[new_parent as usize].push(node);
        let delta = self.cost[node as usize] - new_cost;
        self.cost[node as usize] = new_cost;
        let mut stack: Vec<u32> = self.children[node as usize].clone();
        while let Some(c) = stack.pop() {
            self.cost[c as usize] -= delta;
            stack.extend_from_slice(&self.children[c as usize]);
        }
    }

    /// Node ids from the root to `node`.
    pub fn branch(&self, node: u32) -> Vec<u32> {
        let mut out = vec![node];
        let mut cur = node;
        while self.parent[cur as usize] != ROOT {
            cur = self.parent[cur as usize];
            out.push(cur);
        }
        out.reverse();
        out
    }

    /// The states from the root to `node`.
    pub fn states(&self, node: u32) -> Vec<Vec<f64>> {
        self.branch(node)
            .into_iter()
            .map(|i| self.q(i).to_vec())
            .collect()
    }

    /// Whether `a` is an ancestor of (or equal to) `b`.
    pub fn is_ancestor(&self, a: u32, b: u32) -> bool {
        let mut cur = b;
        loop {
            if cur == a {
                return true;
            }
            cur = self.parent[cur as usize];
            if cur == ROOT {
                return false;
            }
        }
    }

    /// Merge `other` (rooted elsewhere) into this tree through the valid edge
    /// `self_node`–`other_node`: `other` is re-rooted at `other_node`, which becomes a child
    /// of `self_node`. Returns the new id of every node of `other`, indexed by its old id.
    pub fn graft(&mut self, self_node: u32, other: &Tree, other_node: u32) -> Vec<u32> {
        let mut map = vec![ROOT; other.len()];
        // Breadth-first over the undirected tree `other` from `other_node`, in a fixed order
        // (parent first, then children in attachment order).
        let mut queue = std::collections::VecDeque::new();
        map[other_node as usize] = self.add(other.q(other_node), self_node);
        queue.push_back(other_node);
        while let Some(u) = queue.pop_front() {
            let p = other.parent[u as usize];
            let nbrs = std::iter::once(p).chain(other.children[u as usize].iter().copied());
            for v in nbrs {
                if v == ROOT || map[v as usize] != ROOT {
                    continue;
                }
                map[v as usize] = self.add(other.q(v), map[u as usize]);
                queue.push_back(v);
            }
        }
        map
    }
}
