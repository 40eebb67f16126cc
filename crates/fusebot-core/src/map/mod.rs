//! The visual uncertainty map.
#![allow(missing_docs)]
use crate::grid::{Grid, GridSpec};
pub struct VisibilityMap {
    spec: GridSpec,
}
impl VisibilityMap {
    pub fn new(spec: GridSpec) -> Self {
        Self { spec }
    }
    pub fn uncertainty(&self) -> Grid<f32> {
        Grid::filled(self.spec, 1.0)
    }
}
