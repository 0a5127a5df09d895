"""Studies built on the library: the thesis reproduction report and the mounted-Icarus studies.

They compose the package's public pieces (experiments, results, the flight loads) into pages
and figures of docs/; nothing in the library imports them.
"""
