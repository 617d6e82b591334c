"""rtcli's workflow as a Python API: what the commands do, without files unless asked.

The layer between io and cli. The command line parses and prints and calls these; the
sweep engine, the paper study, the benchmarks and notebooks call them too. Results are
frozen objects (`NominalPath`, `TeachSession`, `Voltages`, `Run`, `Report`,
`Comparison`); every error a user can cause is an `RtcliError` with the message and hint
the command line prints. The public names are `rtcli.*` (see `rtcli.__all__`):

- `inputs`: profiles, skew-sine specs, reading rtcli files; `teaching`: teach sessions;
- `replaying`: the feedforward and replays (one, or a lineage of N);
- `reports`: statistics, gates, comparisons; `figures`: matplotlib figures;
- `models`: eigenfrequencies, stability margins, a profile's derived figures;
- `inspection`: any MCAP file; `outputs`: writing results; `results`: the result types.
"""
