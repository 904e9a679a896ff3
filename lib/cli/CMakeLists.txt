# lib/cli — filled in by the harness work
