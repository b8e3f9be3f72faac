"""`wbos-bench sweep`: families of ordinary runs that map where the controller stops coping.

A sweep is a list of searches (`search`: the Search base, bisections, ladders), each deciding its
next run from the results of its previous ones; `driver` plans them from the command's inputs and
runs them on an executor; `record` is what a sweep id names. Every other module is one sweep kind
(push.py, say), which registers itself in `registry.KINDS` where it is defined: a new kind is a new
module here and nothing else (docs/design.md §6.2)."""
