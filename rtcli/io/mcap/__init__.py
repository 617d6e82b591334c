"""MCAP files in and out: the one package that knows the container.

`records` (opcodes, constants, errors, the encoding of a record's fields), `writer`
(`McapOutput`, streaming a file to disk chunk by chunk), `reader` (`read_mcap`,
`parse_mcap`: one pass that validates every CRC and every record bound) and `contents`
(`McapContents` and its decoded views). No exception of a library reaches the user: every
read failure is an `McapFileError` naming the file.
"""

from rtcli.io.mcap.contents import (
    Attachment,
    Container,
    FlatSeries,
    JointStates,
    JointTrajectory,
    McapContents,
    TopicInfo,
    Wrenches,
)
from rtcli.io.mcap.reader import parse_mcap, read_mcap
from rtcli.io.mcap.records import (
    LIBRARY,
    NS_PER_S,
    CorruptFileError,
    McapFileError,
    TopicNotFoundError,
    UnsupportedContentError,
)
from rtcli.io.mcap.writer import McapOutput

__all__ = [
    "LIBRARY",
    "NS_PER_S",
    "Attachment",
    "Container",
    "CorruptFileError",
    "FlatSeries",
    "JointStates",
    "JointTrajectory",
    "McapContents",
    "McapFileError",
    "McapOutput",
    "TopicInfo",
    "TopicNotFoundError",
    "UnsupportedContentError",
    "Wrenches",
    "parse_mcap",
    "read_mcap",
]
