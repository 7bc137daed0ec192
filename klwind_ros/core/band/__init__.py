"""The band and the object: GLI, scene geometry, the band worlds behind one interface."""
