//! Guards of the code itself: the layering of src/.

mod architecture;
