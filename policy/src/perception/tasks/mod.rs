//! One estimator per task: what that task's expert reads (`tasks::<task>::Inputs`), from the views.
//!
//! Every prior an estimator uses (knowledge not read from the current views) is named in its module's
//! documentation with the reason a real robot would have it, and listed in README.md, "What the
//! perception policy knows".

pub mod dual_push_buttons;
pub mod handover;
pub mod handover_item;
pub mod handover_item_easy;
pub mod lift_ball;
pub mod lift_tray;
pub mod pick_laptop;
pub mod pick_plate;
pub mod push_box;
pub mod put_bottle_in_fridge;
pub mod put_item_in_drawer;
pub mod straighten_rope;
pub mod sweep_to_dustpan;
pub mod take_tray_out_of_oven;
