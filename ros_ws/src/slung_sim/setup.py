"""ament_python package definition for slung_sim."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'slung_sim'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/config', glob('config/*.yaml') + glob('config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='slung-load tunnel lab maintainers',
    maintainer_email='maintainers@slung-load-tunnel-lab.org',
    description='Slung-load physics, wall aerodynamics, divergence monitor, nodes and bags.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # nodes: signals handled before the node's module is imported (launch)
            'simulator = slung_sim.ros_common.launch:simulator',
            'wall_aero = slung_sim.ros_common.launch:wall_aero',
            'monitor = slung_sim.ros_common.launch:monitor',
            'recorder = slung_sim.ros_common.launch:recorder',
            'player = slung_sim.ros_common.launch:player',
            'encoder = slung_sim.ros_common.launch:encoder',
            'live_view = slung_sim.ros_common.launch:live_view',
            # offline tools
            'slung-cases = slung_sim.tools.cases_cli:main',
            'slung-closed-loop = slung_sim.tools.closed_loop.run:main',
            'slung-compare = slung_sim.tools.compare_cli:main',
            'slung-bag-recover = slung_sim.tools.recover_cli:main',
            'slung-stability = slung_sim.tools.stability.cli:main',
            'slung-yaw-sweep = slung_sim.tools.yaw_sweep_cli:main',
            'slung-speed-sweep = slung_sim.tools.speed_sweep.cli:main',
            'slung-margin = slung_sim.tools.margin_cli:main',
            'slung-encoder-log = slung_sim.tools.encoder_log_cli:main',
            'slung-pitch-survey = slung_sim.tools.pitch_survey.cli:main',
        ],
    },
)
