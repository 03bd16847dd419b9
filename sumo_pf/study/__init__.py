"""Studies built on the library: lane-centering evaluation over route sets, batch studies on Dask,
reports, the paper's figures. No CLI code (the CLI in ``app/`` parses, calls these and prints)."""
