"""The run directory of SPEC 6.5: best gains, result, history, checkpoint, bag.

Every file is written atomically (a temporary file, then rename), so that a run killed at
any moment leaves either the previous or the new version, never half a file.
"""

import csv
import io
import json
import os
import tempfile

from cyl_arm_ga.strict_json import dumps
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import write_parameter_file


CHECKPOINT = 'checkpoint.json'
CHECKPOINT_KEYS = ('settings', 'elapsed_s')  # what a resume reads, besides the search state
SEARCH_STATE_KEYS = {'ise': 'ga', 'pareto': 'nsga2'}  # by the checkpoint's objective
# median: of the generation's episodes that stayed bounded; diverged: how many did not, and
# the worst reason among them (each one is a row of diverged.csv)
HISTORY_FIELDS = ('generation', 'evaluations', 'best', 'mean', 'worst', 'stall', 'median',
                  'diverged', 'diverged_reason', 'elapsed_s', *GENE_NAMES)


def _file_mode():
    """0666 less the process umask: what open() would give (mkstemp gives 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


FILE_MODE = _file_mode()


class RunDirectoryError(Exception):
    """The output directory cannot be used (not writable, full, not a run to resume)."""


class RunDirectory:
    def __init__(self, path):
        self.path = os.path.abspath(path)
        # as the user gave it: what messages and the run's files name (no absolute path of
        # the machine unless the user gave one)
        self.given = os.path.normpath(path)

    def file(self, name):
        return os.path.join(self.path, name)

    def prepare(self, resume):
        """Create (or, to resume, find) the directory and prove it is writable."""
        if resume:
            if not os.path.isfile(self.file(CHECKPOINT)):
                raise RunDirectoryError(f'resume: no {CHECKPOINT} in {self.path}')
        else:
            if os.path.exists(self.file(CHECKPOINT)):
                raise RunDirectoryError(
                    f'{self.path} already holds a run (set resume:=true to continue it, or '
                    f'choose another output_dir)')
            try:
                os.makedirs(self.path, exist_ok=True)
            except OSError as error:
                raise RunDirectoryError(f'cannot create output_dir {self.path}: '
                                        f'{error.strerror}') from None
        try:
            self.write_text('.write_test', 'ok\n')
            os.remove(self.file('.write_test'))
        except OSError as error:
            raise RunDirectoryError(f'cannot write to output_dir {self.path}: '
                                    f'{error.strerror}') from None

    def write_text(self, name, text):
        descriptor, temporary = tempfile.mkstemp(dir=self.path, prefix=f'.{name}.')
        try:
            with os.fdopen(descriptor, 'w') as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(temporary, FILE_MODE)
            os.replace(temporary, self.file(name))
        except BaseException:
            if os.path.exists(temporary):
                os.remove(temporary)
            raise

    def write_json(self, name, data):
        self.write_text(name, dumps(data, indent=2) + '\n')

    def read_json(self, name):
        with open(self.file(name)) as stream:
            return json.load(stream)

    def write_checkpoint(self, data):
        self.write_json(CHECKPOINT, data)

    def read_checkpoint(self):
        """The checkpoint to resume from; RunDirectoryError (the file left as it is) if it
        cannot be read, is not JSON (e.g. truncated by a full disk) or is not a checkpoint."""
        path = self.file(CHECKPOINT)
        try:
            with open(path, 'rb') as stream:
                data = stream.read()
            checkpoint = json.loads(data.decode('utf-8'))
        except OSError as error:
            raise RunDirectoryError(f'resume: cannot read {path}: {error.strerror}') from None
        except UnicodeDecodeError as error:
            raise RunDirectoryError(f'resume: {path} is not JSON: not UTF-8 text at byte '
                                    f'{error.start}') from None
        except json.JSONDecodeError as error:
            # where the parser stopped: at the end of the text, or in a string never closed
            ends_early = (not error.doc[error.pos:].strip()
                          or error.msg.startswith('Unterminated string'))
            why = ('it ends early (truncated?)' if ends_early else
                   f'{error.msg} at line {error.lineno} column {error.colno}')
            raise RunDirectoryError(f'resume: {path} is not JSON: {why}') from None
        if not isinstance(checkpoint, dict):
            raise RunDirectoryError(f'resume: {path} is not a checkpoint: not a JSON object')
        objective = checkpoint.get('objective', 'ise')
        if objective not in SEARCH_STATE_KEYS:
            raise RunDirectoryError(f'resume: {path} is not a checkpoint: unknown objective '
                                    f'{objective!r}')
        missing = [key for key in (*CHECKPOINT_KEYS, SEARCH_STATE_KEYS[objective])
                   if key not in checkpoint]
        if missing:
            raise RunDirectoryError(f'resume: {path} is not a checkpoint: it lacks '
                                    f'{", ".join(missing)}')
        return checkpoint

    def write_history(self, history):
        stream = io.StringIO()
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(HISTORY_FIELDS)
        for row in history:
            writer.writerow([row['generation'], row['evaluations'], row['best'], row['mean'],
                             row['worst'], row['stall'], row.get('median'),
                             row.get('diverged', ''), row.get('diverged_reason', ''),
                             f"{row.get('elapsed_s', 0.0):.3f}", *row['best_x']])
        self.write_text('history.csv', stream.getvalue())

    def write_rows(self, name, fields, rows):
        """A CSV file: a header of `fields`, then one line per row (a sequence of values)."""
        stream = io.StringIO()
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(fields)
        writer.writerows(rows)
        self.write_text(name, stream.getvalue())

    def write_best_gains(self, config, comment, reference=None):
        descriptor, temporary = tempfile.mkstemp(dir=self.path, prefix='.best_gains.')
        os.close(descriptor)
        write_parameter_file(temporary, config, comment, reference=reference)
        os.chmod(temporary, FILE_MODE)
        os.replace(temporary, self.file('best_gains.yaml'))
