"""Run logs as MCAP: channel names and schemas (``schema``), the fixed-layout protobuf of the
per-tick record (``encoding``), the tick sink that writes them (``writer``), the reader that
checks every CRC and reports damage (``reader``), DataFrames of channels (``frames``) and the
function behind ``fistool run scenario`` (``record``)."""
