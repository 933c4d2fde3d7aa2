//! Material tags for the `material` model: a geom whose material name starts with `reflective` (e.g.
//! `reflective_metal`) or `transparent` (e.g. `transparent_glass`) is reflective or transparent.

/// Material classes the `material` model knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    Reflective,
    Transparent,
}

/// The surface class of every geom, from its material's name.
#[derive(Clone, Debug, Default)]
pub struct MaterialTags {
    per_geom: Vec<Option<Surface>>,
}

impl MaterialTags {
    /// Tags from each geom's material name, in geom-id order (`None`: the geom has no material).
    pub fn from_geom_materials<'a>(materials: impl IntoIterator<Item = Option<&'a str>>) -> MaterialTags {
        let per_geom = materials
            .into_iter()
            .map(|name| {
                let name = name.unwrap_or("");
                if name.starts_with("reflective") {
                    Some(Surface::Reflective)
                } else if name.starts_with("transparent") {
                    Some(Surface::Transparent)
                } else {
                    None
                }
            })
            .collect();
        MaterialTags { per_geom }
    }

    /// The class of a segmentation id (−1 = background: none).
    pub fn surface(&self, geom: i32) -> Option<Surface> {
        usize::try_from(geom)
            .ok()
            .and_then(|g| self.per_geom.get(g).copied().flatten())
    }

    /// Geom ids tagged with `s`.
    pub fn geoms(&self, s: Surface) -> Vec<usize> {
        self.per_geom
            .iter()
            .enumerate()
            .filter(|(_, t)| **t == Some(s))
            .map(|(i, _)| i)
            .collect()
    }
}
