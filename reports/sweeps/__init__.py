"""The report's sweep sections: `section` reads the sweep tables in DIR/sweeps by kind and lays out
every kind's blocks in its registry's order, then how fast each sweep ran (`throughput`); every
other module draws one kind (or, `ladder`, what the ladder kinds share) and registers itself in
`section.SECTIONS` where it is defined, as the kinds of experiments.sweeps do (docs/design.md §6.2)."""
