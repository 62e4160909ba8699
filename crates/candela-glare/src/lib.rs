//! Glare from fisheye pictures (seed App. A, visual comfort; App. F, glare).
