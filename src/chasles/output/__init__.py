"""What a run leaves behind: figures (:mod:`.plot`), the HTML page (:mod:`.report`),
tables and data files (:mod:`.export`). Nothing here changes a result."""
