"""Read ROS 2 messages of chosen topics from an MCAP file or a rosbag2 folder."""

from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from fault_tolerant_planner.nodes.recorder_node import import_message_type


@dataclass(frozen=True)
class LoggedMessage:
    """A decoded message with its log time (receive time, int ns)."""

    topic: str
    log_time_ns: int
    message: object


def mcap_files(path: str | Path) -> list[Path]:
    """The .mcap files of a bag folder, or the file itself."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if not files:
            raise FileNotFoundError(f'{path}: no .mcap file in the folder')
        return files
    return [path]


def read_messages(path: str | Path, topics: list[str] | None = None) -> list[LoggedMessage]:
    """Decode the messages of ``topics`` (all if None) in log-time order."""
    out = []
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            reader = make_reader(stream)
            types = {}
            for schema, channel, message in reader.iter_messages(topics=topics,
                                                                 log_time_order=True):
                if schema.name not in types:
                    types[schema.name] = import_message_type(schema.name)
                out.append(LoggedMessage(channel.topic, message.log_time,
                                         deserialize_message(message.data,
                                                             types[schema.name])))
    out.sort(key=lambda m: m.log_time_ns)
    return out
