//! Pictures of maps and distributions (PNG-ready RGB images), in the manner of the paper's
//! Fig. 3: a top-down projection, a vertical slice and a colour bar. Self-contained: a colour
//! map and a small bitmap font, no plotting dependency.

mod canvas;
mod colormap;
mod font;
mod grid_picture;

pub use canvas::Canvas;
pub use colormap::viridis;
pub use grid_picture::{class_picture, value_picture};
