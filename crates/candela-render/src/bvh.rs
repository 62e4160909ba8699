//! A bounding volume hierarchy over primitive bounds: binned surface-area-heuristic
//! build (Wald 2007, "On fast construction of SAH-based bounding volume hierarchies"),
//! subtrees built in parallel, flattened depth first so that a node's first child
//! follows it in memory.

use crate::math::{Ray, V3};

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: V3,
    pub max: V3,
}

impl Aabb {
    /// The empty box (union identity).
    pub const EMPTY: Aabb = Aabb {
        min: V3::splat(f32::INFINITY),
        max: V3::splat(f32::NEG_INFINITY),
    };
    /// Union with a box.
    #[inline]
    pub fn union(self, b: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(b.min),
            max: self.max.max(b.max),
        }
    }
    /// Union with a point.
    #[inline]
    pub fn grow(self, p: V3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }
    /// Half the surface area (enough for the SAH, which only compares).
    #[inline]
    pub fn half_area(&self) -> f32 {
        let d = self.max - self.min;
        if d.x < 0.0 {
            return 0.0;
        }
        d.x * d.y + d.y * d.z + d.z * d.x
    }
    /// Centre point.
    #[inline]
    pub fn centre(&self) -> V3 {
        (self.min + self.max) * 0.5
    }
    /// Ray slab test; the entry distance when the ray meets the box before `t_max`.
    #[inline]
    pub fn hit(&self, r: &Ray, t_max: f32) -> Option<f32> {
        let t0 = (self.min - r.o).times(r.inv_d);
        let t1 = (self.max - r.o).times(r.inv_d);
        let near = t0.min(t1).max_component().max(0.0);
        // Robust traversal (Ize 2013): widen the far bound by 2 ulp-ish.
        let far = t0.max(t1);
        let far = far.x.min(far.y).min(far.z) * 1.000_000_5;
        (near <= far && near < t_max).then_some(near)
    }
}

/// One flattened node: a leaf holds `count` primitives from `index`, an inner node has
/// its first child right after it and its second child at `index`.
#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub bounds: Aabb,
    pub index: u32,
    pub count: u16,
    pub axis: u16,
}

/// The hierarchy: nodes and the primitive order the leaves refer to. `nodes` is the
/// binary tree as built; traversal uses `wide`, the same tree collapsed to four
/// children per node.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
    wide: Vec<Wide>,
}

/// A node of the 4-wide hierarchy: its children's boxes as planes (so that the four
/// slab tests are one vector loop), and per child either a node (`count` 0) or a leaf
/// of `count` primitives from `first` in `order`. Unused slots (and empty boxes) are
/// the point at +∞ on every axis, which no ray enters before any `t_max` (an inverted
/// box would not do: its slabs give entry 0 and exit +∞).
#[derive(Debug, Clone, Copy)]
struct Wide {
    lo: [[f32; 4]; 3],
    hi: [[f32; 4]; 3],
    first: [u32; 4],
    count: [u16; 4],
}

impl Wide {
    const EMPTY: Wide = Wide {
        lo: [[f32::INFINITY; 4]; 3],
        hi: [[f32::INFINITY; 4]; 3],
        first: [0; 4],
        count: [0; 4],
    };

    /// Entry distances of the ray into the four boxes; infinite where it misses or
    /// enters at or after `t_max`.
    #[inline(always)]
    fn hit4(&self, o: [f32; 3], inv: [f32; 3], t_max: f32) -> [f32; 4] {
        let mut near = [0f32; 4];
        let mut far = [f32::INFINITY; 4];
        for a in 0..3 {
            for i in 0..4 {
                let t0 = (self.lo[a][i] - o[a]) * inv[a];
                let t1 = (self.hi[a][i] - o[a]) * inv[a];
                near[i] = near[i].max(t0.min(t1));
                far[i] = far[i].min(t0.max(t1));
            }
        }
        let mut out = [f32::INFINITY; 4];
        for i in 0..4 {
            // Robust traversal (Ize 2013): the far bound widened by 2 ulp-ish.
            let hit = near[i] <= far[i] * 1.000_000_5 && near[i] < t_max;
            out[i] = if hit { near[i] } else { f32::INFINITY };
        }
        out
    }
}

const BINS: usize = 16;
const MAX_LEAF: usize = 2;
const PARALLEL_MIN: usize = 8192;

/// The build tree: leaves are ranges of the partitioned item array.
enum Tree {
    Leaf(Aabb, u32, u32),
    Inner(Aabb, usize, Box<Tree>, Box<Tree>),
}

struct Item {
    bounds: Aabb,
    centre: V3,
    id: u32,
}

impl Bvh {
    /// Builds over primitive bounds (ids are the positions in `bounds`).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        if bounds.is_empty() {
            return Bvh::default();
        }
        let mut items: Vec<Item> = bounds
            .iter()
            .enumerate()
            .map(|(i, b)| Item {
                bounds: *b,
                centre: b.centre(),
                id: i as u32,
            })
            .collect();
        let tree = build_tree(&mut items, 0);
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * bounds.len() / MAX_LEAF + 1),
            order: items.iter().map(|i| i.id).collect(),
            wide: Vec::new(),
        };
        bvh.flatten(tree);
        bvh.wide = collapse(&bvh.nodes);
        bvh
    }

    fn flatten(&mut self, t: Tree) -> usize {
        let at = self.nodes.len();
        match t {
            Tree::Leaf(b, start, count) => {
                self.nodes.push(Node {
                    bounds: b,
                    index: start,
                    count: count as u16,
                    axis: 0,
                });
            }
            Tree::Inner(b, axis, l, r) => {
                self.nodes.push(Node {
                    bounds: b,
                    index: 0,
                    count: 0,
                    axis: axis as u16,
                });
                self.flatten(*l);
                let second = self.flatten(*r);
                self.nodes[at].index = second as u32;
            }
        }
        at
    }

    /// Visits the primitives of leaves the ray may hit before `t_max`, nearer child
    /// first; `visit(prim, t_max)` returns the new `t_max` (shrunk on a hit) or `None`
    /// to stop.
    #[inline]
    pub fn traverse(
        &self,
        ray: &Ray,
        mut t_max: f32,
        mut visit: impl FnMut(u32, f32) -> Option<f32>,
    ) {
        if self.wide.is_empty() {
            return;
        }
        let o = [ray.o.x, ray.o.y, ray.o.z];
        let inv = [ray.inv_d.x, ray.inv_d.y, ray.inv_d.z];
        // Entries: a child slot (`node · 4 + slot`) and its entry distance.
        let mut stack = [(0u32, 0f32); 96];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.wide[node];
            let t = n.hit4(o, inv, t_max);
            // Hit children, farthest first, so that the nearest is popped first.
            let mut hits = [(0u32, 0f32); 4];
            let mut k = 0;
            for (slot, &ts) in t.iter().enumerate() {
                if ts < f32::INFINITY {
                    let mut j = k;
                    while j > 0 && hits[j - 1].1 < ts {
                        hits[j] = hits[j - 1];
                        j -= 1;
                    }
                    hits[j] = ((node * 4 + slot) as u32, ts);
                    k += 1;
                }
            }
            for &h in &hits[..k] {
                if sp < stack.len() {
                    stack[sp] = h;
                    sp += 1;
                }
            }
            // Pop the next child still nearer than the closest hit: leaves are visited
            // here, a node becomes the next to test.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (code, t_entry) = stack[sp];
                if t_entry >= t_max {
                    continue;
                }
                let w = &self.wide[(code >> 2) as usize];
                let slot = (code & 3) as usize;
                let count = w.count[slot] as usize;
                if count == 0 {
                    node = w.first[slot] as usize;
                    break;
                }
                let first = w.first[slot] as usize;
                for &prim in &self.order[first..first + count] {
                    match visit(prim, t_max) {
                        Some(t) => t_max = t,
                        None => return,
                    }
                }
            }
        }
    }
}

/// The binary tree `nodes` (root first) collapsed into 4-wide nodes: each node takes
/// the children of its binary node and keeps opening the inner child with the largest
/// surface area until it has four (the usual surface-area greedy collapse).
fn collapse(nodes: &[Node]) -> Vec<Wide> {
    let mut wide = Vec::with_capacity(nodes.len() / 2 + 1);
    if nodes.is_empty() {
        return wide;
    }
    wide.push(Wide::EMPTY);
    // A binary leaf at the root: one wide node with that leaf in its first slot.
    if nodes[0].count > 0 {
        fill_slot(&mut wide[0], 0, &nodes[0], 0);
        return wide;
    }
    let mut pending = vec![(0usize, 0usize)]; // (wide index, binary inner node)
    while let Some((w, b)) = pending.pop() {
        let mut kids: Vec<usize> = vec![b + 1, nodes[b].index as usize];
        while kids.len() < 4 {
            let widest = kids
                .iter()
                .enumerate()
                .filter(|(_, &c)| nodes[c].count == 0)
                .max_by(|a, b| {
                    let (x, y) = (
                        nodes[*a.1].bounds.half_area(),
                        nodes[*b.1].bounds.half_area(),
                    );
                    x.total_cmp(&y)
                })
                .map(|(i, _)| i);
            let Some(i) = widest else { break };
            let c = kids.swap_remove(i);
            kids.push(c + 1);
            kids.push(nodes[c].index as usize);
        }
        for (slot, &c) in kids.iter().enumerate() {
            let target = if nodes[c].count == 0 {
                wide.push(Wide::EMPTY);
                pending.push((wide.len() - 1, c));
                wide.len() - 1
            } else {
                0
            };
            fill_slot(&mut wide[w], slot, &nodes[c], target as u32);
        }
    }
    wide
}

/// Slot `slot` of `w` for binary node `n`: a leaf, or the wide node `target`.
fn fill_slot(w: &mut Wide, slot: usize, n: &Node, target: u32) {
    // Inverted or NaN on some axis (NaN must count as empty).
    let empty = (0..3).any(|a| {
        let (lo, hi) = (n.bounds.min.axis(a), n.bounds.max.axis(a));
        lo > hi || lo.is_nan() || hi.is_nan()
    });
    for a in 0..3 {
        let (lo, hi) = if empty {
            (f32::INFINITY, f32::INFINITY)
        } else {
            (n.bounds.min.axis(a), n.bounds.max.axis(a))
        };
        w.lo[a][slot] = lo;
        w.hi[a][slot] = hi;
    }
    if n.count > 0 {
        w.first[slot] = n.index;
        w.count[slot] = n.count;
    } else {
        w.first[slot] = target;
        w.count[slot] = 0;
    }
}

fn bounds_of(items: &[Item]) -> (Aabb, Aabb) {
    let mut b = Aabb::EMPTY;
    let mut c = Aabb::EMPTY;
    for it in items {
        b = b.union(it.bounds);
        c = c.grow(it.centre);
    }
    (b, c)
}

fn leaf(b: Aabb, offset: usize, items: &[Item]) -> Tree {
    Tree::Leaf(b, offset as u32, items.len() as u32)
}

/// Builds over `items`, which start at `offset` in the whole array.
fn build_tree(items: &mut [Item], offset: usize) -> Tree {
    let (b, cb) = bounds_of(items);
    let n = items.len();
    if n <= MAX_LEAF {
        return leaf(b, offset, items);
    }
    let extent = cb.max - cb.min;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let lo = cb.min.axis(axis);
    let span = extent.axis(axis);
    if span.is_nan() || span <= 0.0 {
        // All centres coincide: split in the middle of the list (a leaf cannot hold
        // more than `u16::MAX` primitives, and big leaves are slow).
        if n <= 16 {
            return leaf(b, offset, items);
        }
        let (l, r) = items.split_at_mut(n / 2);
        return join(b, axis, l, r, offset);
    }
    let scale = BINS as f32 / span;
    let bin_of = |c: V3| (((c.axis(axis) - lo) * scale) as usize).min(BINS - 1);
    let mut bin_box = [Aabb::EMPTY; BINS];
    let mut bin_n = [0usize; BINS];
    for it in items.iter() {
        let k = bin_of(it.centre);
        bin_box[k] = bin_box[k].union(it.bounds);
        bin_n[k] += 1;
    }
    // Sweep from the right for the suffix areas, then from the left for the cost.
    let mut right_area = [0f32; BINS];
    let mut acc = Aabb::EMPTY;
    let mut acc_n = 0;
    let mut right_n = [0usize; BINS];
    for k in (1..BINS).rev() {
        acc = acc.union(bin_box[k]);
        acc_n += bin_n[k];
        right_area[k] = acc.half_area();
        right_n[k] = acc_n;
    }
    let mut best = (f32::INFINITY, 0usize);
    let mut left = Aabb::EMPTY;
    let mut left_n = 0;
    for k in 0..BINS - 1 {
        left = left.union(bin_box[k]);
        left_n += bin_n[k];
        if left_n == 0 || right_n[k + 1] == 0 {
            continue;
        }
        let cost = left.half_area() * left_n as f32 + right_area[k + 1] * right_n[k + 1] as f32;
        if cost < best.0 {
            best = (cost, k);
        }
    }
    let leaf_cost = b.half_area() * n as f32;
    // Traversal step costs about one primitive test.
    if n <= 16 && best.0 + b.half_area() >= leaf_cost {
        return leaf(b, offset, items);
    }
    if !best.0.is_finite() {
        let (l, r) = items.split_at_mut(n / 2);
        return join(b, axis, l, r, offset);
    }
    let split = best.1;
    let mut i = 0;
    let mut j = n;
    while i < j {
        if bin_of(items[i].centre) <= split {
            i += 1;
        } else {
            j -= 1;
            items.swap(i, j);
        }
    }
    let (l, r) = items.split_at_mut(i);
    join(b, axis, l, r, offset)
}

fn join(b: Aabb, axis: usize, l: &mut [Item], r: &mut [Item], offset: usize) -> Tree {
    let right = offset + l.len();
    let (lt, rt) = if l.len() + r.len() >= PARALLEL_MIN {
        rayon::join(|| build_tree(l, offset), || build_tree(r, right))
    } else {
        (build_tree(l, offset), build_tree(r, right))
    };
    Tree::Inner(b, axis, Box::new(lt), Box::new(rt))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::v3;

    fn boxes(n: usize) -> Vec<Aabb> {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let p = v3(rnd() * 10.0, rnd() * 10.0, rnd() * 10.0);
                let q = p + v3(rnd(), rnd(), rnd()) * 0.3;
                Aabb { min: p, max: q }
            })
            .collect()
    }

    #[test]
    fn every_primitive_is_in_exactly_one_leaf_inside_its_nodes() {
        let b = boxes(5000);
        let bvh = Bvh::build(&b);
        let mut seen = bvh.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..5000u32).collect::<Vec<_>>());
        for n in &bvh.nodes {
            if n.count > 0 {
                for k in 0..n.count as usize {
                    let pb = b[bvh.order[n.index as usize + k] as usize];
                    assert!(pb.min.x >= n.bounds.min.x && pb.max.z <= n.bounds.max.z);
                }
            }
        }
    }

    #[test]
    fn nearest_hits_with_shrinking_t_max_match_brute_force() {
        // Few primitives (a root with unused slots), and many, from many directions,
        // including axis-parallel ones.
        for n in [1usize, 2, 3, 5, 17, 2000] {
            let b = boxes(n);
            let bvh = Bvh::build(&b);
            for k in 0..300 {
                let f = k as f32;
                let mut d = v3((f * 0.37).sin(), (f * 0.71).cos(), (f * 0.13).sin() - 0.2);
                if k % 7 == 0 {
                    d = v3(0.0, 0.0, if k % 2 == 0 { 1.0 } else { -1.0 });
                }
                let o = v3(
                    5.0 + (f * 0.9).sin() * 8.0,
                    5.0 + (f * 1.3).cos() * 8.0,
                    5.0,
                );
                let ray = Ray::new(o, d.normalized());
                let mut best = f32::INFINITY;
                bvh.traverse(&ray, f32::INFINITY, |p, t| {
                    match b[p as usize].hit(&ray, t) {
                        Some(e) if e < t => {
                            best = e;
                            Some(e)
                        }
                        _ => Some(t),
                    }
                });
                let want = b
                    .iter()
                    .filter_map(|x| x.hit(&ray, f32::INFINITY))
                    .fold(f32::INFINITY, f32::min);
                assert_eq!(best, want, "n {n}, ray {k}");
            }
        }
    }

    #[test]
    fn traversal_finds_the_same_boxes_as_brute_force() {
        let b = boxes(3000);
        let bvh = Bvh::build(&b);
        let ray = Ray::new(v3(-1.0, 5.0, 5.0), v3(1.0, 0.01, -0.02).normalized());
        let mut got = Vec::new();
        bvh.traverse(&ray, f32::INFINITY, |p, t| {
            if b[p as usize].hit(&ray, t).is_some() {
                got.push(p);
            }
            Some(t)
        });
        got.sort_unstable();
        let want: Vec<u32> = (0..3000u32)
            .filter(|&i| b[i as usize].hit(&ray, f32::INFINITY).is_some())
            .collect();
        assert_eq!(got, want);
    }
}
