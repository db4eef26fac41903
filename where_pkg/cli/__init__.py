"""Command-line programs of where_pkg (the scripts/ shims call their main())."""
