"""The MCAP record of an `ifproc run`: ifproc.recorder.Recorder, with the ADC input optional.

The end-to-end run's ADC input (every antenna and pol at 155 MS/s) is ~0.3 GB per ms for the
ATA-42; by default the record holds the beams (every output sample) and every register load, and
the ADC channels are not created.  record_adc=True records it as well (a complete golden file).
"""
from __future__ import annotations

from ifproc.recorder import Recorder


class RunRecorder(Recorder):
    def __init__(self, path: str, config, record_adc: bool = False, **kw):
        self._record_adc = record_adc
        super().__init__(path, config, **kw)

    def _write_description(self, compression: str, scenario: dict, seed) -> None:
        if not self._record_adc:  # called by Recorder.__init__ after it chose the stages
            self.stages = tuple(s for s in self.stages if s != "adc")
        super()._write_description(compression, scenario, seed)

    def input_block(self, first_sample: int, samples) -> None:
        if self._record_adc:
            super().input_block(first_sample, samples)
        else:
            self.input_samples += samples.shape[1]
