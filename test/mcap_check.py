"""An independent reader for the tests: mcap + mcap-ros2-support, no rosbags involved."""
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def read_joint_states_mcap(bag: Path, topic: str = '/robot/joint_states'):
    """(names, positions) of every message on ``topic`` in the bag's .mcap files, in order."""
    files = [bag] if bag.is_file() else sorted(bag.glob('*.mcap'))
    out = []
    for path in files:
        with open(path, 'rb') as stream:
            reader = make_reader(stream, validate_crcs=True, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=[topic]):
                assert channel.message_encoding == 'cdr'
                out.append((list(msg.name), list(msg.position)))
    return out
