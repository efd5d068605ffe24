//! `cells` — one skin cell as sans-IO firmware.
