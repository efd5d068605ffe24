//! `network` — topologies, link timing and the runtimes that drive the cells.
