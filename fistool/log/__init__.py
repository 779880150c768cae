"""Run logs as MCAP: the schemas (``schema``), the tick sink that writes them (``writer``), the
reader that checks every CRC and reports damage (``reader``), DataFrames of channels
(``frames``) and the function behind ``fistool run scenario`` (``record``)."""
