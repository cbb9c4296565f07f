//! Nearest-vertex queries on a mesh (an R*-tree over its positions): finding a map's points
//! again by position, hanging a loose piece on the skin under it.

use rstar::RTree;
use rstar::primitives::GeomWithData;

type Entry = GeomWithData<[f32; 3], u32>;

/// The vertices of a mesh (or a subset), searchable by position.
pub struct VertexTree {
    tree: RTree<Entry>,
}

impl VertexTree {
    /// A tree of `vertices` of `positions` (indices past the end are left out).
    pub fn of(positions: &[[f32; 3]], vertices: impl IntoIterator<Item = u32>) -> VertexTree {
        let entries =
            vertices.into_iter().filter_map(|v| positions.get(v as usize).map(|p| GeomWithData::new(*p, v))).collect();
        VertexTree { tree: RTree::bulk_load(entries) }
    }

    /// A tree of every vertex.
    pub fn all(positions: &[[f32; 3]]) -> VertexTree {
        VertexTree::of(positions, 0..positions.len() as u32)
    }

    /// The vertex nearest `p` and its distance, or `None` for an empty tree.
    pub fn nearest(&self, p: [f32; 3]) -> Option<(u32, f32)> {
        self.nearest_vertex(p).map(|(v, q)| {
            let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
            (v, d)
        })
    }

    /// The vertex nearest `p` and its position.
    pub fn nearest_vertex(&self, p: [f32; 3]) -> Option<(u32, [f32; 3])> {
        self.tree.nearest_neighbor(p).map(|e| (e.data, *e.geom()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_nearest_of_the_vertices_it_holds() {
        let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        let tree = VertexTree::of(&positions, [1, 2, 7]);
        assert_eq!(tree.nearest([0.1, 0.0, 0.0]).map(|n| n.0), Some(1), "vertex 0 is not in the tree");
        let (v, d) = tree.nearest([0.0, 1.5, 0.0]).unwrap();
        assert_eq!(v, 2);
        assert!((d - 0.5).abs() < 1e-6);
        assert!(VertexTree::of(&positions, []).nearest([0.0; 3]).is_none());
    }
}
