"""`ros2 bag record | play | info | reindex`, on the project's MCAP bag library.

rosbag2 is not installable from PyPI, so the verbs keep its command lines, logs and output
(ROS_FORMATS.md) on top of `cyl_arm_bag`: bag directories that ROS 2 Jazzy's own
`ros2 bag` opens, and that these verbs open in turn. The library (and rclpy) is imported by
the verbs only, so that the other `ros2` commands neither wait for it nor need the workspace.
"""

import datetime
import os
import signal
import sys
import threading


DESCRIPTION = 'Various rosbag related sub-commands'
STORAGE_IDS = ('mcap',)


def add_arguments(parser):
    verbs = parser.add_subparsers(title='Commands', metavar='', dest='verb')
    _add_record(verbs.add_parser('record', help='Record ROS data to a bag',
                                 description='Record ROS data to a bag'))
    _add_play(verbs.add_parser('play', help='Play back ROS data from a bag',
                               description='Play back ROS data from a bag'))
    info = verbs.add_parser('info', help='Print information about a bag to the screen',
                            description='Print information about a bag to the screen')
    _add_reader_arguments(info)
    info.add_argument('-t', '--topic-name', action='store_true',
                      help='Only display topic names.')
    reindex = verbs.add_parser('reindex', help='Reconstruct metadata file for a bag',
                               description='Reconstruct metadata file for a bag')
    _add_reader_arguments(reindex)
    parser.set_defaults(_verb_parser=parser)


def _add_reader_arguments(parser):
    parser.add_argument('bag_path', help='Bag to open')
    parser.add_argument('-s', '--storage', default='mcap', choices=STORAGE_IDS,
                        help="Storage implementation of bag. Default: 'mcap'")


def _add_record(parser):
    parser.add_argument('topics', nargs='*', default=[], metavar='TOPICS',
                        help='List of topics to record.')
    parser.add_argument('-a', '--all', action='store_true',
                        help='Record all topics.')
    parser.add_argument('--all-topics', action='store_true', help='Record all topics.')
    parser.add_argument('-e', '--regex', default='',
                        help='Record only topics matching the regular expression.')
    parser.add_argument('-x', '--exclude-regex', default='',
                        help='Exclude topics matching the regular expression '
                             '(with --all or --regex).')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='Record hidden topics as well.')
    parser.add_argument('-o', '--output',
                        help='Destination of the bagfile to create, defaults to a timestamped '
                             'folder in the current directory.')
    parser.add_argument('-s', '--storage', default='mcap',
                        help="Storage identifier to be used, defaults to 'mcap'.")
    parser.add_argument('-b', '--max-bag-size', type=int, default=0,
                        help='Maximum size in bytes before the bagfile will be split. '
                             'Default: 0, recording written in single bagfile and splitting '
                             'is disabled.')
    parser.add_argument('-d', '--max-bag-duration', type=int, default=0,
                        help='Maximum duration in seconds before the bagfile will be split. '
                             'Default: 0, recording written in single bagfile and splitting '
                             'is disabled.')
    parser.add_argument('--storage-config-file',
                        help='Path to a yaml file defining storage specific configurations '
                             '(MCAP: chunkSize, compression).')
    parser.add_argument('-p', '--polling-interval', type=int, default=100,
                        help='Time in ms to wait between querying available topics for '
                             'recording. Default: 100')
    parser.add_argument('--custom-data', nargs='*', default=[], metavar='KEY=VALUE',
                        help='Store custom data in metadata.yaml.')


def _add_play(parser):
    _add_reader_arguments(parser)
    parser.add_argument('-r', '--rate', type=float, default=1.0,
                        help='rate at which to play back messages. Valid range > 0.0.')
    parser.add_argument('-l', '--loop', action='store_true',
                        help='enables loop playback when playing a bagfile: it starts back at '
                             'the beginning on reaching the end and plays indefinitely.')
    parser.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                        help='topics to replay, separated by space. If none specified, all '
                             'topics will be replayed.')
    parser.add_argument('--clock', type=float, nargs='?', const=40.0, default=0.0,
                        metavar='HZ',
                        help='Publish to /clock at a specific frequency in Hz, to act as a ROS '
                             'Time Source. Value must be positive. Defaults to not publishing. '
                             'Without a value: 40 Hz.')
    parser.add_argument('--start-offset', type=float, default=0.0,
                        help='Start the playback player this many seconds into the bag file.')
    parser.add_argument('-d', '--delay', type=float, default=0.0,
                        help='Sleep duration before play (each loop), in seconds. Negative '
                             'durations invalid.')
    parser.add_argument('-p', '--start-paused', action='store_true',
                        help='Start the playback player in a paused state (SPACE resumes).')
    parser.add_argument('--disable-keyboard-controls', action='store_true',
                        help='disables keyboard controls for playback')
    parser.add_argument('-m', '--remap', nargs='+', default=[], metavar='OLD:=NEW',
                        help='list of topics to be remapped: in the form '
                             '"old_topic1:=new_topic1 old_topic2:=new_topic2 etc."')
    parser.add_argument('--qos-profile-overrides-path', metavar='FILE', default=None,
                        help='Path to a yaml file defining overrides of the QoS profile for '
                             'specific topics.')


def _error(text):
    """An error as ros2bag returns it (printed on stderr, exit code 1)."""
    return f'[ERROR] [ros2bag]: {text}'


def _missing(path):
    if not os.path.exists(path):
        return _error(f"bag file '{path}' does not exist!")
    return None


def main(args):
    if args.verb == 'record':
        return record(args)
    if args.verb == 'play':
        return play(args)
    if args.verb == 'info':
        return info(args)
    if args.verb == 'reindex':
        return reindex(args)
    args._verb_parser.print_help()
    return 0


# -- info / reindex ----------------------------------------------------------------------------

def info(args):
    from cyl_arm_bag import BagReader
    from cyl_arm_ros2.api.bag_info import format_bag_info
    from cyl_arm_ros2.api.bag_info import format_topic_names

    if _missing(args.bag_path):
        return _missing(args.bag_path)
    try:
        reader = BagReader(args.bag_path)
    except (OSError, ValueError) as error:
        return _error(f'Could not read metadata for {args.bag_path}: {error}')
    if args.topic_name:
        print(format_topic_names(reader.metadata), end='')
    else:
        print(format_bag_info(reader.metadata, reader.bag_size), end='')
    return 0


def reindex(args):
    from cyl_arm_bag import reindex as reindex_bag

    if not os.path.isdir(args.bag_path):
        return _error(f"Must specify a bag directory: '{args.bag_path}'")
    try:
        metadata = reindex_bag(args.bag_path)
    except (OSError, ValueError) as error:
        return _error(f'Reindexing {args.bag_path} failed: {error}')
    print(f"Reindexed '{args.bag_path}': {len(metadata.files)} file(s), "
          f'{metadata.message_count} message(s)')
    return 0


# -- record ------------------------------------------------------------------------------------

def _storage_config(path):
    """chunkSize and compression of a rosbag2 MCAP storage config file."""
    if not path:
        return {}
    import yaml

    with open(path, encoding='utf-8') as stream:
        config = yaml.safe_load(stream) or {}
    options = {}
    if 'chunkSize' in config:
        options['chunk_size'] = int(config['chunkSize'])
    if 'compression' in config:
        options['compression'] = str(config['compression']).lower()
    return options


def _custom_data(pairs):
    data = {}
    for pair in pairs:
        key, sep, value = pair.partition('=')
        if not sep or not key:
            raise ValueError(f"custom data '{pair}' is not KEY=VALUE")
        data[key] = value
    return data


def record(args):
    if args.storage not in STORAGE_IDS:
        return _error(f"Could not load/open plugin with storage id '{args.storage}'")
    if not (args.all or args.all_topics or args.regex or args.topics):
        return _error('Need to specify one of options: --all, --all-topics, --regex or topics')
    output = args.output or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    if os.path.isdir(output):
        return _error(f"Output folder '{output}' already exists.")

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from cyl_arm_bag import BagWriter
    from cyl_arm_bag.recorder import Recorder

    try:
        options = _storage_config(args.storage_config_file)
        writer = BagWriter(output, max_bagfile_size=args.max_bag_size,
                           max_bagfile_duration=args.max_bag_duration,
                           custom_data=_custom_data(args.custom_data), **options)
    except (OSError, ValueError) as error:
        return _error(str(error))
    stop = _stop_on_signals()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('rosbag2_recorder')
    logger = node.get_logger()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    recorder = None
    try:
        logger.info('Listening for topics...')
        topics = None if (args.all or args.all_topics or args.regex) else args.topics
        recorder = Recorder(node, writer, topics=topics, exclude=args.exclude_regex or None,
                            include=args.regex or None,
                            include_hidden_topics=args.include_hidden_topics,
                            polling_interval=args.polling_interval / 1000.0)
        logger.info('Recording...')
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    finally:
        if recorder is not None:
            recorder.stop()
        writer.close()
        logger.info('Recording stopped')
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _stop_on_signals():
    """An Event set by SIGINT or SIGTERM (instead of rclpy's handler, which shuts the context
    down before the bag is closed and the last logs are out)."""
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


# -- play --------------------------------------------------------------------------------------

def _remappings(pairs):
    remap = {}
    for pair in pairs:
        old, sep, new = pair.partition(':=')
        if not sep or not old or not new:
            raise ValueError(f"remapping '{pair}' is not OLD:=NEW")
        remap[old] = new
    return remap


def _qos_overrides(path):
    """{topic: profile dict} of a QoS override file (rosbag2's format: a map of topic names to
    policies; what a topic's entry leaves out takes rclcpp's default)."""
    if path is None:
        return {}
    import yaml

    from cyl_arm_bag import qos as qos_format

    with open(path, encoding='utf-8') as stream:
        try:
            content = yaml.safe_load(stream)
        except yaml.YAMLError as error:
            mark = getattr(error, 'problem_mark', None)
            where = f' (line {mark.line + 1})' if mark is not None else ''
            raise ValueError(f"'{path}' is not YAML{where}") from None
    if not isinstance(content, dict) or not all(isinstance(v, dict) for v in content.values()):
        raise ValueError(f"'{path}' is not a map of topic names to QoS policies")
    overrides = {}
    for topic, entry in content.items():
        try:
            overrides[topic] = qos_format.normalize(entry)
            qos_format.to_rclpy(overrides[topic])  # refuses an unknown policy value here
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"'{path}': invalid QoS of topic '{topic}': {error}") from None
    return overrides


def play(args):
    if args.rate <= 0:
        return 'Invalid rate: must be positive'
    if args.delay < 0:
        return 'Invalid delay value: must be non-negative'
    if args.clock < 0:
        return 'Invalid clock frequency: must be positive'

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from cyl_arm_bag import BagReader
    from cyl_arm_bag.player import Player

    if _missing(args.bag_path):
        return _missing(args.bag_path)
    try:
        reader = BagReader(args.bag_path)
        remap = _remappings(args.remap)
        overrides = _qos_overrides(args.qos_profile_overrides_path)
    except (OSError, ValueError) as error:
        return _error(str(error))
    stop = _stop_on_signals()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('rosbag2_player')
    player = None
    restore_terminal = None
    try:
        player = Player(node, reader, rate=args.rate, loop=args.loop, topics=args.topics,
                        start_offset=args.start_offset, delay=args.delay,
                        clock_hz=args.clock or None, remap=remap,
                        start_paused=args.start_paused, qos_overrides=overrides)
        node.get_logger().info(f'Set rate to {args.rate:g}')
        if not args.disable_keyboard_controls:
            restore_terminal = _keyboard_controls(player, node.get_logger())
        worker = threading.Thread(target=player.play)
        worker.start()
        while worker.is_alive() and not stop.wait(0.05):
            pass
        player.stop()
        worker.join()
    finally:
        if restore_terminal is not None:
            restore_terminal()
        if player is not None:
            player.destroy()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _keyboard_controls(player, logger):
    """SPACE on stdin pauses / resumes, as rosbag2's keyboard controls (a terminal is put in
    cbreak mode; returns the function that restores it, or None)."""
    try:
        fd = sys.stdin.fileno()
    except (AttributeError, ValueError, OSError):
        return None
    restore = None
    if os.isatty(fd):
        import termios
        import tty

        saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)

        def restore():
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)

    def read_keys():
        while True:
            try:
                key = os.read(fd, 1)
            except OSError:
                return
            if not key:
                return
            if key == b' ':
                player.toggle_paused()

    threading.Thread(target=read_keys, daemon=True).start()
    logger.info('Press SPACE for Pause/Resume')
    return restore
