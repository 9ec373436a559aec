from setuptools import find_packages, setup

package_name = "uv_control_nodes"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uv-sim maintainers",
    maintainer_email="maintainers@uv-sim.example.org",
    description="Controllers, supervisor and thruster interpreter of the underwater vehicle graph.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "thruster_interpreter = uv_control_nodes.nodes.thruster_interpreter:main",
            "command_player = uv_control_nodes.nodes.command_player:main",
            "orientation_controller = uv_control_nodes.nodes.orientation_controller:main",
            "position_controller = uv_control_nodes.nodes.position_controller:main",
            "supervisor = uv_control_nodes.nodes.supervisor:main",
            "teleop = uv_control_nodes.nodes.teleop:main",
            "joy_evdev = uv_control_nodes.nodes.joy_evdev:main",
            "keyboard_teleop = uv_control_nodes.nodes.keyboard_teleop:main",
            "bottom_follower = uv_control_nodes.nodes.bottom_follower:main",
            "alvin_autopilot = uv_control_nodes.nodes.alvin_autopilot:main",
            "console = uv_control_nodes.tools.console:main",
            "batch = uv_control_nodes.tools.batch:main",
        ],
    },
)
