"""The command line: parse, call the library, render.  Nothing else lives here."""
