//! Print the configuration reference generated from the schema (the content of `docs/configuration.md`):
//! `cargo run -p excavator_sim --example config_reference > docs/configuration.md`.

fn main() {
    print!("{}", excavator_sim::config::reference_markdown());
}
