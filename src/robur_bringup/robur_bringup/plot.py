"""The run plot: θ desired/measured per DOF, tracking error, motor speeds, torques, power."""
import numpy as np


def draw(series, path: str, title: str = 'robur run') -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    deg = np.degrees
    fig, ax = plt.subplots(5, 1, figsize=(10, 13), sharex=True)
    tw, td = series['t_wing'], series['t_drives']
    for key, label, color in (('front', 'dihedral', 'C0'), ('rear', 'shoulder incidence', 'C1')):
        ax[0].plot(tw, deg(series[f'{key}_desired']), '--', color=color, lw=1,
                   label=f'{label} θ*')
        ax[0].plot(tw, deg(series[f'{key}_measured']), color=color, lw=1, label=f'{label} θ')
        ax[1].plot(tw, deg(series[f'{key}_desired'] - series[f'{key}_measured']), color=color,
                   lw=1, label=label)
    for k in range(4):
        ax[2].plot(td, series['speed'][:, k], lw=0.8, label=f'motor_{k + 1}')
        ax[3].plot(td, series['torque'][:, k], lw=0.8, label=f'motor_{k + 1}')
    ax[4].plot(td, series['power'], color='C3', lw=0.8, label='sum of the four drives')
    labels = ('θ (deg)', 'tracking error θ* − θ (deg)', 'motor speed (rad/s)',
              'motor torque (N·m)', 'electrical power (W)')
    for a, text in zip(ax, labels):
        a.set_ylabel(text)
        a.grid(alpha=0.3)
        a.legend(loc='upper right', fontsize=7, ncol=4)
    ax[-1].set_xlabel('time (s)')
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
