//! (placeholder until this room is written)
