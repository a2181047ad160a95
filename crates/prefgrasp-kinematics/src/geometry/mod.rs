//! Object geometry, hand collision shapes, contact queries and depth
//! rendering (parry3d, f64). *Being written (issue 3).*
