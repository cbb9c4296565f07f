//! A head's look as its file gives it: per-vertex colours (materials, vertex colours, textures
//! sampled at the vertex: what exports carry) and the colour textures themselves with each
//! triangle corner's coordinates, so that the renderer draws a texture finer than the mesh per
//! pixel instead of blurred between vertices.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// What a file says a head looks like.
#[derive(Clone, Debug)]
pub struct Look {
    /// Per vertex, linear RGBA: the material's colour times the vertex colours times the
    /// texture at the vertex; `None` where the file gives it no material (DynaFeX's part
    /// colours show there: eyes, teeth).
    pub colours: Vec<Option<[f32; 4]>>,
    /// The colour textures, where the file has any that could be read.
    pub textures: Option<Textures>,
}

/// A triangle's texture and where its corners sample it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexturedTriangle {
    /// Index into [`Textures::images`].
    pub image: u32,
    /// Per corner, the coordinates in the image (origin top left, repeating, glTF's way).
    pub uv: [[f32; 2]; 3],
    /// Per corner, linear RGBA the texture is multiplied by (the material's colour times the
    /// vertex colours): a corner's own, since a vertex on a material's border has two.
    pub factor: [[f32; 4]; 3],
}

/// Colour textures and the triangles that sample them.
#[derive(Clone, Debug)]
pub struct Textures {
    /// The images (sRGB RGBA8), shared by every view of the face.
    pub images: Arc<Vec<image::RgbaImage>>,
    /// Per mesh triangle (the mesh's order), its texture; `None` where it has none.
    pub triangles: Vec<Option<TexturedTriangle>>,
    /// Tells this set from every other, so that a renderer uploads each set once.
    pub id: u64,
}

impl Textures {
    /// A set of textures, given an id of its own.
    pub fn new(images: Vec<image::RgbaImage>, triangles: Vec<Option<TexturedTriangle>>) -> Self {
        static NEXT: AtomicU64 = AtomicU64::new(1);
        Textures { images: Arc::new(images), triangles, id: NEXT.fetch_add(1, Ordering::Relaxed) }
    }

    /// Whether it fits a mesh of `triangles` triangles, every image index in range.
    pub fn fits(&self, triangles: usize) -> bool {
        self.triangles.len() == triangles
            && self.triangles.iter().flatten().all(|t| (t.image as usize) < self.images.len())
    }
}

impl Look {
    /// Drops what does not fit a mesh of `vertices` vertices and `triangles` triangles (a look
    /// kept from another mesh): no look when the colours do not fit, no textures when they do not.
    pub fn fitted(self, vertices: usize, triangles: usize) -> Option<Look> {
        (self.colours.len() == vertices)
            .then(|| Look { textures: self.textures.filter(|t| t.fits(triangles)), colours: self.colours })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_set_has_its_own_id_and_a_look_from_another_mesh_is_dropped() {
        let a = Textures::new(vec![image::RgbaImage::new(1, 1)], vec![None]);
        let b = Textures::new(Vec::new(), vec![None]);
        assert_ne!(a.id, b.id);
        let look = Look { colours: vec![Some([1.0; 4]); 3], textures: Some(a.clone()) };
        assert!(look.clone().fitted(3, 1).is_some_and(|l| l.textures.is_some()));
        assert!(look.clone().fitted(3, 2).is_some_and(|l| l.textures.is_none()), "textures for other triangles");
        assert!(look.fitted(4, 1).is_none(), "colours for other vertices");
        let corner = TexturedTriangle { image: 0, uv: [[0.0; 2]; 3], factor: [[1.0; 4]; 3] };
        assert!(!Textures::new(Vec::new(), vec![Some(corner)]).fits(1), "an image index past the images");
    }
}
