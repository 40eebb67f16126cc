//! Pictures of maps and distributions (PNG-ready RGB images), in the manner of the paper's
//! Fig. 3: a top-down projection, a vertical slice and a colour bar; and one picture per
//! extraction step in the manner of Figs. 2–4. Self-contained: a colour
//! map and a small bitmap font, no plotting dependency.

mod canvas;
mod colormap;
mod font;
mod grid_picture;
mod step_picture;

pub use canvas::Canvas;
pub use colormap::viridis;
pub use grid_picture::{class_picture, value_picture};
pub use step_picture::step_picture;
