//! Writers for meshes and point clouds (OBJ with groups, binary PLY with properties).
